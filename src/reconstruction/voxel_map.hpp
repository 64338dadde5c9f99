// Incremental voxel merge of world-frame points (private to svnav::reconstruction).
//
// Hand-written instead of pcl::VoxelGrid: VoxelGrid is a batch filter that sorts the whole cloud
// on every call, so re-filtering a growing map after each frame costs O(map) per frame; a hash
// of voxel accumulators costs O(frame). PCL's octree centroid containers would work too but keep
// every raw point alive and average the packed rgb float as a number.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "svnav/reconstruction.hpp"

namespace svnav {

class VoxelMap {
 public:
  explicit VoxelMap(double voxel_size_m) : inv_size_(1.0 / voxel_size_m) {
    voxels_.reserve(1 << 16);
  }

  /// Adds a point with colour, observation range and weight (> 0) to its voxel.
  void add(const Eigen::Vector3f& p_m, const cv::Vec3b& bgr, float range_m, float weight) {
    if (!p_m.allFinite()) return;
    Voxel& v = voxels_[key_of(p_m)];
    v.sum_w += weight;
    v.sum_wp += weight * p_m.cast<double>();
    for (int c = 0; c < 3; ++c) v.sum_bgr[c] += bgr[c];
    ++v.count;
    v.min_range_m = std::min(v.min_range_m, range_m);
  }

  std::size_t size() const { return voxels_.size(); }
  void clear() { voxels_.clear(); }

  /// One point per voxel, sorted by key so the output does not depend on hash order.
  void extract(ColouredCloud& out) const {
    std::vector<std::pair<uint64_t, const Voxel*>> order;
    order.reserve(voxels_.size());
    for (const auto& kv : voxels_) order.emplace_back(kv.first, &kv.second);
    std::sort(order.begin(), order.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    out.clear();
    out.xyz_m.reserve(order.size());
    out.bgr.reserve(order.size());
    out.range_m.reserve(order.size());
    for (const auto& [key, v] : order) {
      out.xyz_m.push_back((v->sum_wp / v->sum_w).cast<float>());
      cv::Vec3b bgr;
      for (int c = 0; c < 3; ++c) {
        bgr[c] = static_cast<uint8_t>((v->sum_bgr[c] + v->count / 2) / v->count);
      }
      out.bgr.push_back(bgr);
      out.range_m.push_back(v->min_range_m);
    }
  }

 private:
  struct Voxel {
    double sum_w = 0.0;
    Eigen::Vector3d sum_wp = Eigen::Vector3d::Zero();
    uint32_t sum_bgr[3] = {0, 0, 0};
    uint32_t count = 0;
    float min_range_m = 1e30f;
  };

  // 21 bits per axis (offset binary): +-10 km at 1 cm voxels.
  uint64_t key_of(const Eigen::Vector3f& p) const {
    constexpr int64_t kOffset = int64_t{1} << 20;
    constexpr int64_t kMask = (int64_t{1} << 21) - 1;
    uint64_t key = 0;
    for (int a = 0; a < 3; ++a) {
      const int64_t i = static_cast<int64_t>(std::floor(p[a] * inv_size_)) + kOffset;
      key = (key << 21) | static_cast<uint64_t>(std::clamp<int64_t>(i, 0, kMask));
    }
    return key;
  }

  double inv_size_;
  std::unordered_map<uint64_t, Voxel> voxels_;
};

}  // namespace svnav
