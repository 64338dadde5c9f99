#include "matcher/speckle.hpp"

#include <algorithm>
#include <cassert>
#include <cstdlib>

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

// Records the end of run `id` and adds its pixels to its region.
void close_run(Run* runs, int32_t id, int end) {
  runs[id].span |= end << 16;
  runs[find_root(runs, id)].area += end - (runs[id].span & 0xFFFF);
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
  Run* runs = reinterpret_cast<Run*>(runs_.data);
  int32_t count = 0;

  for (int y = 0; y < h; ++y) {
    const int16_t* d = disparity.ptr<int16_t>(y);
    const int16_t* up = y > 0 ? disparity.ptr<int16_t>(y - 1) : nullptr;
    int32_t* label = labels_.ptr<int32_t>(y & 1);
    const int32_t* label_up = labels_.ptr<int32_t>((y + 1) & 1);
    int32_t current = -1;
    int32_t last_up = -1;  // region most recently joined to `current`
    for (int x = 0; x < w; ++x) {
      const int v = d[x];
      if (v == invalid) {
        current = -1;
        continue;
      }
      if (current < 0 || std::abs(v - d[x - 1]) > max_diff) {
        if (current >= 0) close_run(runs, current, x);
        current = count++;
        runs[current] = {current, 0, y, x};
        last_up = -1;
      }
      label[x] = current;
      if (up != nullptr && up[x] != invalid && std::abs(v - up[x]) <= max_diff &&
          label_up[x] != last_up) {
        last_up = label_up[x];
        unite(runs, current, last_up);
      }
      if (x + 1 == w || d[x + 1] == invalid) close_run(runs, current, x + 1);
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
