// Incremental voxel merge of world-frame points (private to svnav::reconstruction).
//
// Hand-written instead of pcl::VoxelGrid: VoxelGrid is a batch filter that sorts the whole cloud
// on every call, so re-filtering a growing map after each frame costs O(map) per frame; a hash
// of voxel accumulators costs O(frame). PCL's octree centroid containers would work too but keep
// every raw point alive and average the packed rgb float as a number.
//
// Layout: voxels live in 8x8x8 bricks (an open-addressing hash of brick coordinates -> a dense
// table of voxel indices), the accumulators in one array in creation order. A frame's points
// arrive in image order, so consecutive points share a brick and the accumulators they touch
// were created together: memory access stays local. A plain hash per voxel (std::unordered_map,
// or open addressing over voxel keys) spent most of its time in cache misses: 6-8 ms per frame
// against about 1 ms for this.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "svnav/reconstruction.hpp"

namespace svnav {

/// An append-only array in fixed chunks: growing never copies or re-touches what is stored
/// (a std::vector doubling its 10+ MB of voxels cost page faults and copies on every growth).
template <typename T, int kChunkBits = 14>
class ChunkedArray {
 public:
  std::size_t size() const { return size_; }
  T& operator[](std::size_t i) { return chunks_[i >> kChunkBits][i & kMaskIndex]; }
  const T& operator[](std::size_t i) const { return chunks_[i >> kChunkBits][i & kMaskIndex]; }
  T& emplace_back() {
    if ((size_ >> kChunkBits) == chunks_.size()) {
      chunks_.push_back(std::make_unique<T[]>(std::size_t{1} << kChunkBits));
    }
    T& slot = (*this)[size_++];
    slot = T{};
    return slot;
  }
  /// Forgets the elements; keeps the chunks for reuse.
  void clear() { size_ = 0; }

 private:
  static constexpr std::size_t kMaskIndex = (std::size_t{1} << kChunkBits) - 1;
  std::vector<std::unique_ptr<T[]>> chunks_;
  std::size_t size_ = 0;
};

class VoxelMap {
 public:
  explicit VoxelMap(double voxel_size_m) : size_(voxel_size_m), inv_size_(1.0 / voxel_size_m) {
    rehash(1 << 12);
  }

  /// Adds a point with colour, observation range and weight (> 0) to its voxel.
  void add(const Eigen::Vector3f& p_m, const cv::Vec3b& bgr, float range_m, float weight) {
    if (!p_m.allFinite()) return;
    int64_t i[3];
    Eigen::Vector3f in_voxel;  // position relative to the voxel's corner, in [0, size)
    for (int a = 0; a < 3; ++a) {
      // floor() without the libm call (baseline x86-64 has no rounding instruction).
      const double x = p_m[a] * inv_size_;
      const auto t = static_cast<int64_t>(x);
      const int64_t f = t - (x < static_cast<double>(t));
      i[a] = std::clamp<int64_t>(f + kOffset, 0, kMask);
      in_voxel[a] = static_cast<float>((x - static_cast<double>(f)) * size_);
    }
    Voxel& v = voxel(i);
    v.sum_w += weight;
    v.sum_wp += weight * in_voxel;
    for (int c = 0; c < 3; ++c) v.sum_bgr[c] += bgr[c];
    ++v.count;
    v.min_range_m = std::min(v.min_range_m, range_m);
  }

  std::size_t size() const { return voxels_.size(); }
  void clear() {
    voxels_.clear();
    bricks_.clear();
    std::fill(slots_.begin(), slots_.end(), kEmpty);
    last_brick_key_ = kNoKey;
  }

  /// One point per voxel, sorted by key so the output does not depend on insertion order.
  void extract(ColouredCloud& out) const {
    std::vector<const Voxel*> order(voxels_.size());
    // (ChunkedArray elements never move, so pointers stay valid.)
    for (std::size_t i = 0; i < voxels_.size(); ++i) order[i] = &voxels_[i];
    std::sort(order.begin(), order.end(),
              [](const Voxel* a, const Voxel* b) { return a->key < b->key; });
    out.clear();
    out.xyz_m.reserve(order.size());
    out.bgr.reserve(order.size());
    out.range_m.reserve(order.size());
    for (const Voxel* v : order) {
      const auto axis = [&](int shift) {
        return static_cast<double>(static_cast<int64_t>((v->key >> shift) & kMask) - kOffset);
      };
      const Eigen::Vector3d corner(axis(42), axis(21), axis(0));
      out.xyz_m.push_back((corner * size_ + (v->sum_wp / v->sum_w).cast<double>()).cast<float>());
      cv::Vec3b bgr;
      for (int c = 0; c < 3; ++c) {
        bgr[c] = static_cast<uint8_t>((v->sum_bgr[c] + v->count / 2) / v->count);
      }
      out.bgr.push_back(bgr);
      out.range_m.push_back(v->min_range_m);
    }
  }

 private:
  static constexpr uint32_t kEmpty = 0xFFFFFFFFu;
  static constexpr uint64_t kNoKey = ~uint64_t{0};
  // 21 bits per axis (offset binary): +-10 km at 1 cm voxels.
  static constexpr int64_t kOffset = int64_t{1} << 20;
  static constexpr int64_t kMask = (int64_t{1} << 21) - 1;
  static constexpr int kBrickBits = 3;  // 8 voxels per brick edge

  struct Voxel {
    uint64_t key = 0;  // voxel coordinates, 21 bits each (x highest): the output order
    // Single precision keeps a voxel at 40 bytes (the merge is bound by memory traffic). The
    // sums are of positions relative to the voxel's corner (below one voxel edge), so their
    // rounding stays far below a micrometre.
    float sum_w = 0.0f;
    Eigen::Vector3f sum_wp = Eigen::Vector3f::Zero();
    uint32_t sum_bgr[3] = {0, 0, 0};
    uint32_t count = 0;
    float min_range_m = 1e30f;
  };
  struct Brick {
    uint64_t key = 0;
    uint32_t index[1 << (3 * kBrickBits)] = {};  // voxel index per cell, or kEmpty
  };

  static uint64_t pack(int64_t x, int64_t y, int64_t z) {
    return (static_cast<uint64_t>(x) << 42) | (static_cast<uint64_t>(y) << 21) |
           static_cast<uint64_t>(z);
  }

  std::size_t slot_of(uint64_t key) const {
    return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_);
  }

  Brick& brick(uint64_t key) {
    if (key == last_brick_key_) return bricks_[last_brick_];
    const std::size_t mask = slots_.size() - 1;
    std::size_t s = slot_of(key);
    for (; slots_[s] != kEmpty; s = (s + 1) & mask) {
      if (bricks_[slots_[s]].key == key) break;
    }
    if (slots_[s] == kEmpty) {
      slots_[s] = static_cast<uint32_t>(bricks_.size());
      Brick& b = bricks_.emplace_back();
      b.key = key;
      std::fill(std::begin(b.index), std::end(b.index), kEmpty);
      const uint32_t created = slots_[s];
      if (2 * bricks_.size() > slots_.size()) rehash(2 * slots_.size());
      last_brick_ = created;
    } else {
      last_brick_ = slots_[s];
    }
    last_brick_key_ = key;
    return bricks_[last_brick_];
  }

  Voxel& voxel(const int64_t* i) {
    constexpr int64_t cell = (int64_t{1} << kBrickBits) - 1;
    Brick& b = brick(pack(i[0] >> kBrickBits, i[1] >> kBrickBits, i[2] >> kBrickBits));
    uint32_t& index = b.index[(i[0] & cell) | ((i[1] & cell) << kBrickBits) |
                              ((i[2] & cell) << (2 * kBrickBits))];
    if (index == kEmpty) {
      index = static_cast<uint32_t>(voxels_.size());
      voxels_.emplace_back().key = pack(i[0], i[1], i[2]);
    }
    return voxels_[index];
  }

  void rehash(std::size_t slots) {
    slots_.assign(slots, kEmpty);
    shift_ = 64;
    for (std::size_t n = slots; n > 1; n >>= 1) --shift_;
    const std::size_t mask = slots - 1;
    for (std::size_t b = 0; b < bricks_.size(); ++b) {
      std::size_t s = slot_of(bricks_[b].key);
      while (slots_[s] != kEmpty) s = (s + 1) & mask;
      slots_[s] = static_cast<uint32_t>(b);
    }
  }

  double size_;
  double inv_size_;
  int shift_ = 48;
  std::vector<uint32_t> slots_;  // brick hash: index into bricks_, or kEmpty
  ChunkedArray<Brick, 8> bricks_;
  ChunkedArray<Voxel> voxels_;
  uint64_t last_brick_key_ = kNoKey;  // the brick the previous point fell into
  uint32_t last_brick_ = 0;
};

}  // namespace svnav
