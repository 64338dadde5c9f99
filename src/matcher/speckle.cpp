#include "matcher/speckle.hpp"

#include <algorithm>
#include <cassert>
#include <cstdlib>
#include <cstring>

namespace svnav::detail {

namespace {

// Run record: parent (union-find), area (summed at roots), row, packed [begin, end).
struct Run {
  int32_t parent, area, row, span;
};
static_assert(sizeof(Run) == 4 * sizeof(int32_t), "Run must be four int32");

int32_t find_root(Run* runs, int32_t id) {
  while (runs[id].parent != id) {
    runs[id].parent = runs[runs[id].parent].parent;  // path halving
    id = runs[id].parent;
  }
  return id;
}

// Joins two regions; the smaller id becomes the root, so parent[id] <= id always holds.
void unite(Run* runs, int32_t a, int32_t b) {
  a = find_root(runs, a);
  b = find_root(runs, b);
  if (a == b) return;
  if (b < a) std::swap(a, b);
  runs[b].parent = a;
  runs[a].area += runs[b].area;
}

}  // namespace

void SpeckleFilter::apply(cv::Mat& disparity, int16_t invalid, int max_size, int max_diff) {
  assert(disparity.type() == CV_16SC1);
  const int w = disparity.cols, h = disparity.rows;
  if (w == 0 || h == 0 || max_size <= 0) return;
  // Worst case one run per pixel; widths fit the 16-bit halves of Run::span.
  assert(w < 32768);
  const int max_runs = w * h;
  if (runs_.empty() || runs_.total() < static_cast<std::size_t>(max_runs)) {
    runs_.create(1, max_runs, CV_32SC4);
  }
  labels_.create(2, w, CV_32S);
  links_.create(3, w, CV_8U);
  Run* runs = reinterpret_cast<Run*>(runs_.data);
  uint8_t* joins_left = links_.ptr<uint8_t>(0);
  uint8_t* joins_up = links_.ptr<uint8_t>(1);
  uint8_t* join_here = links_.ptr<uint8_t>(2);
  int32_t count = 0;

  for (int y = 0; y < h; ++y) {
    const int16_t* d = disparity.ptr<int16_t>(y);
    const int16_t* up = disparity.ptr<int16_t>(std::max(y - 1, 0));
    int32_t* label = labels_.ptr<int32_t>(y & 1);
    const int32_t* label_up = labels_.ptr<int32_t>((y + 1) & 1);
    // Which neighbours each pixel joins, in loops the compiler vectorises. |a - b| <= max_diff is
    // tested in 16-bit wrap-around arithmetic; where it wraps, one side is invalid anyway.
    const auto range = static_cast<uint16_t>(2 * max_diff);
    auto close = [&](int16_t a, int16_t b) {
      return static_cast<uint16_t>(a - b + max_diff) <= range;
    };
    joins_left[0] = 0;
    for (int x = 1; x < w; ++x) {
      joins_left[x] =
          static_cast<uint8_t>((d[x] != invalid) & (d[x - 1] != invalid) & close(d[x], d[x - 1]));
    }
    // Pixels where a run must be joined to the run above: joined upwards, and not already joined
    // to the same run above through its left neighbour.
    for (int x = 0; x < w; ++x) {
      joins_up[x] = static_cast<uint8_t>((y > 0) & (d[x] != invalid) & (up[x] != invalid) &
                                         close(d[x], up[x]));
    }
    join_here[0] = joins_up[0];
    for (int x = 1; x < w; ++x) {
      const int same = joins_left[x] & joins_up[x - 1] & (label_up[x] == label_up[x - 1]);
      join_here[x] = static_cast<uint8_t>(joins_up[x] & (same ^ 1));
    }
    // Runs of pixels joined to their left neighbour, each joined to the runs above it.
    int x = 0;
    while (x < w) {
      if (d[x] == invalid) {
        ++x;
        continue;
      }
      const int begin = x;
      const void* end = std::memchr(joins_left + x + 1, 0, static_cast<std::size_t>(w - x - 1));
      x = end != nullptr ? static_cast<int>(static_cast<const uint8_t*>(end) - joins_left) : w;
      const int32_t id = count++;
      runs[id] = {id, 0, y, begin | x << 16};
      std::fill(label + begin, label + x, id);
      for (int k = begin; k < x; ++k) {
        if (join_here[k]) unite(runs, id, label_up[k]);
      }
      runs[find_root(runs, id)].area += x - begin;
    }
  }

  // Parents precede children, so one forward pass resolves every run to its root; regions of
  // at most max_size pixels are cleared run by run.
  for (int32_t id = 0; id < count; ++id) runs[id].parent = runs[runs[id].parent].parent;
  for (int32_t id = 0; id < count; ++id) {
    if (runs[runs[id].parent].area > max_size) continue;
    int16_t* d = disparity.ptr<int16_t>(runs[id].row);
    std::fill(d + (runs[id].span & 0xFFFF), d + (runs[id].span >> 16), invalid);
  }
}

}  // namespace svnav::detail
