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

// Labels the runs of rows [y0, y1) (ids from y0 * w, so bands never share one) and joins them
// within those rows. `labels` holds three rows: two rolling ones and a copy of the first row's;
// `links` three rows of flags. Returns the number of runs. Everything the inner loops read is a
// local value: stores through uint8_t pointers would otherwise force reloads.
int32_t label_rows(const cv::Mat& disparity, int y0, int y1, int16_t invalid, int max_diff,
                   Run* runs, int32_t* labels, uint8_t* links) {
  const int w = disparity.cols;
  uint8_t* const joins_left = links;
  uint8_t* const joins_up = links + w;
  uint8_t* const join_here = links + 2 * w;
  // |a - b| <= max_diff in 16-bit wrap-around arithmetic; where it wraps, one side is invalid.
  const auto range = static_cast<uint16_t>(2 * max_diff);
  const auto offset = static_cast<uint16_t>(max_diff);
  int32_t count = 0;
  for (int y = y0; y < y1; ++y) {
    const int16_t* d = disparity.ptr<int16_t>(y);
    const int16_t* up = disparity.ptr<int16_t>(std::max(y - 1, 0));
    int32_t* label = labels + ((y - y0) & 1) * w;
    const int32_t* label_up = labels + ((y - y0 + 1) & 1) * w;
    const int not_first = y != y0;
    // Which neighbours each pixel joins, in loops the compiler vectorises.
    joins_left[0] = 0;
    for (int x = 1; x < w; ++x) {
      joins_left[x] = static_cast<uint8_t>(
          (d[x] != invalid) & (d[x - 1] != invalid) &
          (static_cast<uint16_t>(static_cast<uint16_t>(d[x] - d[x - 1]) + offset) <= range));
    }
    for (int x = 0; x < w; ++x) {
      joins_up[x] = static_cast<uint8_t>(
          not_first & (d[x] != invalid) & (up[x] != invalid) &
          (static_cast<uint16_t>(static_cast<uint16_t>(d[x] - up[x]) + offset) <= range));
    }
    // Where a run must be joined to the run above: joined upwards, and not already joined to
    // the same run above through its left neighbour.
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
      const int32_t id = y0 * w + count++;
      runs[id] = {id, 0, y, begin | x << 16};
      std::fill(label + begin, label + x, id);
      for (int k = begin; k < x; ++k) {
        if (join_here[k]) unite(runs, id, label_up[k]);
      }
      runs[find_root(runs, id)].area += x - begin;
    }
    if (y == y0) std::copy(label, label + w, labels + 2 * w);
  }
  return count;
}

}  // namespace

void SpeckleFilter::apply(cv::Mat& disparity, int16_t invalid, int max_size, int max_diff,
                          int bands, Runner runner, void* context) {
  assert(disparity.type() == CV_16SC1);
  const int w = disparity.cols, h = disparity.rows;
  if (w == 0 || h == 0 || max_size <= 0) return;
  // Worst case one run per pixel; widths fit the 16-bit halves of Run::span.
  assert(w < 32768);
  bands = std::max(1, std::min(bands, h));
  if (runs_.empty() || runs_.total() < static_cast<std::size_t>(w) * h) {
    runs_.create(1, w * h, CV_32SC4);
  }
  labels_.create(3 * bands, w, CV_32S);
  links_.create(3 * bands, w, CV_8U);
  counts_.create(1, bands, CV_32S);
  Run* runs = reinterpret_cast<Run*>(runs_.data);
  auto band_rows = [&](int b) { return std::make_pair(h * b / bands, h * (b + 1) / bands); };
  // |a - b| <= max_diff in 16-bit wrap-around arithmetic; where it wraps, one side is invalid.
  const auto range = static_cast<uint16_t>(2 * max_diff);
  auto close = [&](int16_t a, int16_t b) {
    return static_cast<uint16_t>(a - b + max_diff) <= range;
  };

  auto label_band = [&](int band) {
    const auto [y0, y1] = band_rows(band);
    counts_.at<int32_t>(band) =
        label_rows(disparity, y0, y1, invalid, max_diff, runs, labels_.ptr<int32_t>(3 * band),
                   links_.ptr<uint8_t>(3 * band));
  };
  auto run = [&](int count, auto&& task) {
    if (runner != nullptr) {
      runner(context, count, TaskRef(task));
    } else {
      for (int i = 0; i < count; ++i) task(i);
    }
  };
  run(bands, label_band);

  // Join the bands across their borders.
  for (int band = 1; band < bands; ++band) {
    const int y0 = band_rows(band).first;
    const int16_t* d = disparity.ptr<int16_t>(y0);
    const int16_t* up = disparity.ptr<int16_t>(y0 - 1);
    const auto [up0, up1] = band_rows(band - 1);
    const int32_t* label = labels_.ptr<int32_t>(3 * band + 2);
    const int32_t* label_up = labels_.ptr<int32_t>(3 * (band - 1) + ((up1 - 1 - up0) & 1));
    for (int x = 0; x < w; ++x) {
      if (d[x] != invalid && up[x] != invalid && close(d[x], up[x])) {
        unite(runs, label[x], label_up[x]);
      }
    }
  }

  // Parents precede children (bands in order), so one forward pass resolves every run to its
  // root; then regions of at most max_size pixels are cleared run by run.
  for (int band = 0; band < bands; ++band) {
    const int32_t base = band_rows(band).first * w;
    const int32_t end = base + counts_.at<int32_t>(band);
    for (int32_t id = base; id < end; ++id) runs[id].parent = runs[runs[id].parent].parent;
  }
  auto clear_band = [&](int band) {
    const int32_t base = band_rows(band).first * w;
    const int32_t end = base + counts_.at<int32_t>(band);
    for (int32_t id = base; id < end; ++id) {
      if (runs[runs[id].parent].area > max_size) continue;
      int16_t* d = disparity.ptr<int16_t>(runs[id].row);
      std::fill(d + (runs[id].span & 0xFFFF), d + (runs[id].span >> 16), invalid);
    }
  };
  run(bands, clear_band);
}

}  // namespace svnav::detail
