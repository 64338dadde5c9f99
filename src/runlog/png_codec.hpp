// Fast lossless PNG encoding for run logs (libpng directly; decoding goes through cv::imdecode).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace svnav::runlog {

/// Encodes a CV_8UC1, CV_8UC3 (BGR, stored as RGB) or CV_16SC1/CV_16UC1 image (stored as 16-bit
/// grey; CV_16S samples keep their two's complement bit pattern) as PNG into `out` (replaced).
/// `level` is the zlib level 0..9. Returns false with `error` set when libpng fails.
bool encode_png(const cv::Mat& image, int level, std::vector<uint8_t>& out, std::string& error);

}  // namespace svnav::runlog
