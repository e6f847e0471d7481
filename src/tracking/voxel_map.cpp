#include "voxel_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "hida/core/voxel_hash.hpp"

namespace hida::tracking {

namespace {
uint64_t voxel_key(const Eigen::Vector3d& p, double inv_voxel) {
  const Cell c = cell_of(p.cast<float>(), float(inv_voxel));
  return cell_key(c.x, c.y, c.z);
}
}  // namespace

void VoxelMap::integrate(const Pyramid& keyframe, const Eigen::Isometry3d& world_from_camera) {
  if (keyframe.levels.empty()) return;
  surfels_.clear();
  const PyramidLevel& l = keyframe.levels[0];
  const bool rgb = !keyframe.rgb.empty();
  if (voxels_.empty()) has_rgb_ = rgb;
  has_rgb_ = has_rgb_ && rgb;
  const Eigen::Matrix3d R = world_from_camera.linear();
  for (size_t i = 0; i < l.points.size(); ++i) {
    // Every return counts, not only those with a normal: thin parts (chair legs, table edges)
    // have none, and without them the network called the demo's chairs doors.
    if (!l.has_point(i)) continue;
    const Eigen::Vector3d p = world_from_camera * l.points[i].cast<double>();
    Voxel& v = voxels_[voxel_key(p, inv_voxel_)];
    v.position_sum += p.cast<float>();
    if (l.valid(i)) v.normal_sum += (R * l.normals[i].cast<double>()).cast<float>();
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
    out.normals.push_back(nn > 0 ? Eigen::Vector3f(v.normal_sum / nn) : Eigen::Vector3f::Zero());
    if (has_rgb_)
      out.rgb.push_back({uint8_t(v.rgb_sum[0] / v.count), uint8_t(v.rgb_sum[1] / v.count),
                         uint8_t(v.rgb_sum[2] / v.count)});
  }
  return out;
}

void VoxelMap::render(const Eigen::Isometry3d& camera_from_world, double max_depth_m,
                      PyramidLevel& view) const {
  const size_t n = size_t(view.width) * size_t(view.height);
  const Eigen::Vector3f nan = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  view.points.assign(n, nan);
  view.normals.assign(n, nan);
  const Eigen::Matrix3f R = camera_from_world.linear().cast<float>();
  const Eigen::Vector3f t = camera_from_world.translation().cast<float>();
  const float half_voxel = 0.5f / float(inv_voxel_), max_z = float(max_depth_m);
  if (surfels_.empty()) {
    surfels_.reserve(voxels_.size());
    for (const auto& [key, v] : voxels_)
      if (v.normal_sum.norm() > 0)
        surfels_.push_back({v.position_sum / float(v.count), v.normal_sum.normalized()});
  }
  for (const Surfel& s : surfels_) {
    const Eigen::Vector3f p = R * s.position + t;
    if (!(p.z() > 0.1f && p.z() < max_z)) continue;
    const Eigen::Vector3f normal = R * s.normal;
    if (!(normal.dot(p) < 0)) continue;  // back face
    const float u = view.fx * p.x() / p.z() + view.cx, w = view.fy * p.y() / p.z() + view.cy;
    const int radius = int(view.fx * half_voxel / p.z() + 0.5f);
    const int u0 = std::max(0, int(std::lround(u)) - radius),
              u1 = std::min(view.width - 1, int(std::lround(u)) + radius);
    const int v0 = std::max(0, int(std::lround(w)) - radius),
              v1 = std::min(view.height - 1, int(std::lround(w)) + radius);
    for (int y = v0; y <= v1; ++y)
      for (int x = u0; x <= u1; ++x) {
        const size_t i = size_t(y) * size_t(view.width) + size_t(x);
        if (view.points[i].z() <= p.z()) continue;  // nearer one there (NaN compares false)
        view.points[i] = p;
        view.normals[i] = normal;
      }
  }
}

size_t VoxelMap::memory_bytes() const {
  // Nodes (key, value, next pointer, cached hash) and the bucket array.
  return voxels_.size() * (sizeof(uint64_t) + sizeof(Voxel) + 2 * sizeof(void*)) +
         voxels_.bucket_count() * sizeof(void*) + surfels_.capacity() * sizeof(Surfel);
}

}  // namespace hida::tracking
