// Speckle filter for CV_16S disparity maps (private to the matcher module).
//
// Same result as cv::filterSpeckles (4-connected regions whose neighbouring values differ by at
// most max_diff; regions of at most max_size pixels become `invalid`), computed with run-length
// union-find in two passes instead of a flood fill per region: about 5x faster on VGA maps,
// where OpenCV's version costs as much as the whole matcher.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>

namespace svnav::detail {

class SpeckleFilter {
 public:
  /// Filters `disparity` (CV_16S) in place. Pixels equal to `invalid` belong to no region.
  void apply(cv::Mat& disparity, int16_t invalid, int max_size, int max_diff);

 private:
  cv::Mat runs_;    // int32 per run: parent, area, row, begin | end << 16 (scratch)
  cv::Mat labels_;  // int32, two rows of run ids
  cv::Mat links_;   // uint8 flags of the current row: joins left, joins up, joins up here
};

}  // namespace svnav::detail
