// PNG writing through libpng rather than cv::imencode: OpenCV does not expose the row filter and
// always runs libpng's adaptive filter search, which doubles the encode time of a VGA frame
// (measured here: 37 ms -> 14 ms per colour + disparity pair with the SUB filter and Z_RLE).
// The files are ordinary PNGs that any decoder (cv::imdecode included) reads.
#include "png_codec.hpp"

#include <png.h>
#include <zlib.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <new>

namespace svnav::runlog {
namespace {

struct PngContext {
  std::vector<uint8_t>* out = nullptr;
  char message[160] = {};
};

// libpng reports errors through these callbacks; the default ones print to stderr, which the
// library must never do.
void on_png_error(png_structp png, png_const_charp message) {
  auto* ctx = static_cast<PngContext*>(png_get_error_ptr(png));
  std::snprintf(ctx->message, sizeof ctx->message, "%s", message ? message : "libpng error");
  png_longjmp(png, 1);
}

void on_png_warning(png_structp, png_const_charp) {}

void on_png_write(png_structp png, png_bytep data, png_size_t size) {
  auto* ctx = static_cast<PngContext*>(png_get_io_ptr(png));
  try {
    ctx->out->insert(ctx->out->end(), data, data + size);
  } catch (const std::bad_alloc&) {
    png_error(png, "out of memory");
  }
}

void on_png_flush(png_structp) {}

bool host_is_little_endian() {
  const uint16_t one = 1;
  uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// Everything between setjmp and a possible longjmp is plain C data (no destructors skipped).
bool write_png(const cv::Mat& image, int level, PngContext& ctx) {
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, &ctx, on_png_error, on_png_warning);
  if (!png) {
    std::snprintf(ctx.message, sizeof ctx.message, "png_create_write_struct failed");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    std::snprintf(ctx.message, sizeof ctx.message, "png_create_info_struct failed");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, &ctx, on_png_write, on_png_flush);
  png_set_compression_level(png, level);
  // Run-length matching finds the long repeats of disparity maps (invalid pixels, flat
  // regions) at a fraction of the default strategy's cost; SUB is the cheapest useful filter.
  png_set_compression_strategy(png, Z_RLE);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  const bool sixteen = image.depth() == CV_16S || image.depth() == CV_16U;
  const int colour = image.channels() == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY;
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.cols),
               static_cast<png_uint_32>(image.rows), sixteen ? 16 : 8, colour, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (image.channels() == 3) png_set_bgr(png);
  if (sixteen && host_is_little_endian()) png_set_swap(png);  // PNG samples are big-endian
  for (int r = 0; r < image.rows; ++r) {
    png_write_row(png, const_cast<png_bytep>(image.ptr<uint8_t>(r)));
  }
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

bool encode_png(const cv::Mat& image, int level, std::vector<uint8_t>& out, std::string& error) {
  const int type = image.type();
  if (image.empty() ||
      (type != CV_8UC1 && type != CV_8UC3 && type != CV_16SC1 && type != CV_16UC1)) {
    error = "PNG encoder: unsupported image (type " + std::to_string(type) + ")";
    return false;
  }
  out.clear();
  PngContext ctx;
  ctx.out = &out;
  if (!write_png(image, level, ctx)) {
    error = std::string("PNG encoder: ") + ctx.message;
    return false;
  }
  return true;
}

}  // namespace svnav::runlog
