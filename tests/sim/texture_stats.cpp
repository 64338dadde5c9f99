// sim_texture_stats: prints the 9x9-patch contrast of real photographs (opencv-doc) and of the
// simulator's materials, and the JPEG quality of the webcam images there (docs/simulation.md,
// "Real materials" and "Real camera"). Usage: sim_texture_stats [OPENCV_DATA_DIR]
#include <cstdio>
#include <exception>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "real_texture_stats.hpp"

namespace {

using namespace svnav::sim;
using namespace svnav::sim::test;

/// IJG quality (1..100) whose standard luminance table is closest to the first quantisation
/// table of a JPEG file; -1 when the file has none.
int jpeg_quality(const std::string& path) {
  static const int kStd[64] = {16,  11,  10,  16,  24, 40, 51,  61,  12,  12,  14,  19,  26,
                               58,  60,  55,  14,  13, 16, 24,  40,  57,  69,  56,  14,  17,
                               22,  29,  51,  87,  80, 62, 18,  22,  37,  56,  68,  109, 103,
                               77,  24,  35,  55,  64, 81, 104, 113, 92,  49,  64,  78,  87,
                               103, 121, 120, 101, 72, 92, 95,  98,  112, 100, 103, 99};
  static const int kZigzag[64] = {0,  1,  8,  16, 9,  2,  3,  10, 17, 24, 32, 25, 18, 11, 4,  5,
                                  12, 19, 26, 33, 40, 48, 41, 34, 27, 20, 13, 6,  7,  14, 21, 28,
                                  35, 42, 49, 56, 57, 50, 43, 36, 29, 22, 15, 23, 30, 37, 44, 51,
                                  58, 59, 52, 45, 38, 31, 39, 46, 53, 60, 61, 54, 47, 55, 62, 63};
  std::ifstream f(path, std::ios::binary);
  const std::vector<unsigned char> b((std::istreambuf_iterator<char>(f)),
                                     std::istreambuf_iterator<char>());
  for (std::size_t i = 0; i + 5 + 64 < b.size(); ++i) {
    if (b[i] != 0xFF || b[i + 1] != 0xDB || (b[i + 4] >> 4) != 0) continue;
    const unsigned char* q = &b[i + 5];  // 8-bit table, zigzag order
    int best = -1;
    long best_err = 1L << 40;
    for (int quality = 1; quality <= 100; ++quality) {
      const int scale = quality < 50 ? 5000 / quality : 200 - 2 * quality;
      long err = 0;
      for (int k = 0; k < 64; ++k) {
        const int v = std::clamp((kStd[kZigzag[k]] * scale + 50) / 100, 1, 255);
        err += std::abs(v - q[k]);
      }
      if (err < best_err) {
        best_err = err;
        best = quality;
      }
    }
    return best;
  }
  return -1;
}

void print(const char* label, const PatchStats& s) {
  std::printf("| %s | %d | %.1f | %.2f (%.2f-%.2f) | %.2f |\n", label, s.patches, s.mean_grey,
              s.sobel_median, s.sobel_p10, s.sobel_p90, s.raw_median);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string dir = argc > 1 ? argv[1] : "/usr/share/doc/opencv-doc/examples/data";
    std::printf("Real photographs (%s)\n\n", dir.c_str());
    std::printf(
        "| material: image [x, y, w, h], what (mm/px) | patches | mean grey | x-Sobel "
        "patch std median (p10-p90) | raw patch std median |\n|---|---|---|---|---|\n");
    for (const RealRegion& r : real_regions()) {
      const std::string label = std::string(r.material) + ": " + r.image + " [" +
                                std::to_string(r.rect.x) + ", " + std::to_string(r.rect.y) + ", " +
                                std::to_string(r.rect.width) + ", " +
                                std::to_string(r.rect.height) + "], " + r.what + " (" +
                                std::to_string(r.mm_per_px).substr(0, 4) + ")";
      print(label.c_str(), patch_stats(real_grey(dir, r.image), r.rect));
    }
    std::printf("\nJPEG quality (IJG scale, from the luminance table):");
    for (const char* f : {"left01.jpg", "right01.jpg", "stuff.jpg", "aloeL.jpg", "leuvenA.jpg"})
      std::printf(" %s %d;", f, jpeg_quality(dir + "/" + f));
    std::printf("\n");
    if (argc > 2) return 0;
    const SimCameraParams ideal;  // today's default camera (noise_sigma 1.5)
    const SimCameraParams real = real_camera(SimCameraParams{}, 1);
    std::printf(
        "\nRendered surfaces (built-in and shipped worlds) at their class's pixel size, "
        "left image centre 320x240: default camera | real_camera(seed 1)\n\n");
    std::printf(
        "| surface (class, mm/px) | mean grey | x-Sobel median | raw median | mean grey "
        "| x-Sobel median (p10-p90) | raw median | real x-Sobel range |\n"
        "|---|---|---|---|---|---|---|---|\n");
    for (const Surface& s : shipped_surfaces()) {
      const std::string cls = real_material_class(s);
      const RealRange range = real_range(dir, cls);
      const PatchStats a = rendered_stats(s, range.mm_per_px, ideal);
      const PatchStats b = rendered_stats(s, range.mm_per_px, real);
      std::printf(
          "| %s (%s, %.2f) | %.0f | %.2f | %.2f | %.0f | %.2f (%.2f-%.2f) | %.2f | "
          "%.2f-%.2f |\n",
          s.name.c_str(), cls.c_str(), range.mm_per_px, a.mean_grey, a.sobel_median, a.raw_median,
          b.mean_grey, b.sobel_median, b.sobel_p10, b.sobel_p90, b.raw_median, range.sobel_min,
          range.sobel_max);
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sim_texture_stats: %s\n", e.what());
    return 1;
  }
}
