// Speckle filter for CV_16S disparity maps (private to the matcher module).
//
// Same result as cv::filterSpeckles (4-connected regions whose neighbouring values differ by at
// most max_diff; regions of at most max_size pixels become `invalid`), computed with run-length
// union-find instead of a flood fill per region: several times faster on VGA maps, where
// OpenCV's version costs about as much as matching. Row bands are labelled in parallel and
// joined at their borders.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>

#include "matcher/worker_pool.hpp"

namespace svnav::detail {

class SpeckleFilter {
 public:
  /// Runs task(i) for i in [0, count), possibly in parallel.
  using Runner = void (*)(void* context, int count, TaskRef task);

  /// Filters `disparity` (CV_16S) in place, in `bands` row bands run through `runner`. Pixels
  /// equal to `invalid` belong to no region.
  void apply(cv::Mat& disparity, int16_t invalid, int max_size, int max_diff, int bands = 1,
             Runner runner = nullptr, void* context = nullptr);

 private:
  cv::Mat runs_;    // int32 x 4 per run: parent, area, row, begin | end << 16
  cv::Mat labels_;  // int32 run ids: per band two rolling rows and a copy of its first row
  cv::Mat links_;   // uint8 per band: joins-left, joins-up, joins-up-here flags of a row
  cv::Mat counts_;  // int32 runs per band
};

}  // namespace svnav::detail
