#include "calibrate_io.hpp"

#include <unistd.h>
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

#include "svnav/camera.hpp"
#include "svnav/error.hpp"

namespace fs = std::filesystem;

namespace svnav::calibrate_app {

cv::Size parse_size(const std::string& text, const std::string& option) {
  static const std::regex kSize(R"(\s*(\d{1,5})\s*[xX]\s*(\d{1,5})\s*)");
  std::smatch m;
  if (!std::regex_match(text, m, kSize) || std::stoi(m[1]) < 1 || std::stoi(m[2]) < 1)
    throw Error(option + " must look like WIDTHxHEIGHT (e.g. 9x6), got '" + text + "'");
  return {std::stoi(m[1]), std::stoi(m[2])};
}

std::vector<std::string> parse_pair(const std::string& text, const std::string& option,
                                    const std::string& what) {
  const auto comma = text.find(',');
  if (comma == std::string::npos || comma == 0 || comma + 1 == text.size() ||
      text.find(',', comma + 1) != std::string::npos)
    throw Error(option + " must be two " + what + ", got '" + text + "'");
  return {text.substr(0, comma), text.substr(comma + 1)};
}

std::vector<std::string> expand_all(const std::vector<std::string>& specs,
                                    const std::string& option) {
  std::vector<std::string> out;
  for (const std::string& spec : specs) {
    try {
      const std::vector<std::string> paths = expand_image_paths(spec);
      out.insert(out.end(), paths.begin(), paths.end());
    } catch (const Error& e) {
      throw Error(option + ": " + e.what());
    }
  }
  return out;
}

void write_file_atomically(const std::string& path, const std::string& content) {
  const fs::path target(path);
  std::error_code ec;
  if (target.has_parent_path()) fs::create_directories(target.parent_path(), ec);
  const fs::path tmp = target.parent_path() /
                       ("." + target.filename().string() + ".tmp" + std::to_string(::getpid()));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out) {
      fs::remove(tmp, ec);
      throw Error("'" + path + "': cannot write the file");
    }
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error("'" + path + "': cannot write the file (" + ec.message() + ")");
  }
}

void write_png_atomically(const std::string& path, const cv::Mat& image) {
  std::vector<uchar> bytes;
  if (!cv::imencode(".png", image, bytes)) throw Error("'" + path + "': cannot encode the PNG");
  write_file_atomically(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace svnav::calibrate_app
