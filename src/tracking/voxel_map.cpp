#include "voxel_map.hpp"

#include <cmath>

namespace hida::tracking {

namespace {
// 21 bits per axis: +-20 km at 2 cm, far beyond any room.
uint64_t voxel_key(const Eigen::Vector3d& p, double inv_voxel) {
  auto cell = [&](double x) { return uint64_t(int64_t(std::floor(x * inv_voxel)) & 0x1FFFFF); };
  return cell(p.x()) | cell(p.y()) << 21 | cell(p.z()) << 42;
}
}  // namespace

void VoxelMap::integrate(const Pyramid& keyframe, const Eigen::Isometry3d& world_from_camera) {
  if (keyframe.levels.empty()) return;
  const PyramidLevel& l = keyframe.levels[0];
  const bool rgb = !keyframe.rgb.empty();
  if (voxels_.empty()) has_rgb_ = rgb;
  has_rgb_ = has_rgb_ && rgb;
  const Eigen::Matrix3d R = world_from_camera.linear();
  for (size_t i = 0; i < l.points.size(); ++i) {
    if (!l.valid(i)) continue;
    const Eigen::Vector3d p = world_from_camera * l.points[i].cast<double>();
    Voxel& v = voxels_[voxel_key(p, inv_voxel_)];
    v.position_sum += p.cast<float>();
    v.normal_sum += (R * l.normals[i].cast<double>()).cast<float>();
    if (rgb)
      for (int c = 0; c < 3; ++c) v.rgb_sum[size_t(c)] += keyframe.rgb[i][size_t(c)];
    ++v.count;
  }
}

PointCloud VoxelMap::cloud() const {
  PointCloud out;
  out.xyz.reserve(voxels_.size());
  out.normals.reserve(voxels_.size());
  if (has_rgb_) out.rgb.reserve(voxels_.size());
  for (const auto& [key, v] : voxels_) {
    const float inv = 1.f / float(v.count);
    out.xyz.push_back(v.position_sum * inv);
    const float nn = v.normal_sum.norm();
    out.normals.push_back(nn > 0 ? Eigen::Vector3f(v.normal_sum / nn) : Eigen::Vector3f::UnitZ());
    if (has_rgb_)
      out.rgb.push_back({uint8_t(v.rgb_sum[0] / v.count), uint8_t(v.rgb_sum[1] / v.count),
                         uint8_t(v.rgb_sum[2] / v.count)});
  }
  return out;
}

size_t VoxelMap::memory_bytes() const {
  // Nodes (key, value, next pointer, cached hash) and the bucket array.
  return voxels_.size() * (sizeof(uint64_t) + sizeof(Voxel) + 2 * sizeof(void*)) +
         voxels_.bucket_count() * sizeof(void*);
}

}  // namespace hida::tracking
