// The fused map: a voxel hash of running means (position, normal, colour).
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>
#include <Eigen/Geometry>

#include "hida/core/point_cloud.hpp"
#include "pyramid.hpp"

namespace hida::tracking {

class VoxelMap {
 public:
  explicit VoxelMap(double voxel_m) : inv_voxel_(1.0 / voxel_m) {}
  // Adds the level-0 points of a keyframe seen from world_from_camera (with their normals where
  // the pyramid has one).
  void integrate(const Pyramid& keyframe, const Eigen::Isometry3d& world_from_camera);
  void clear() { voxels_.clear(), surfels_.clear(); }
  PointCloud cloud() const;  // one point per voxel: mean position, normal (zero if none), colour
  // The map as a camera at `camera_from_world` would see it through `view`'s pinhole (its size
  // and intrinsics are kept): per pixel the nearest voxel's mean point and normal in the camera
  // frame, NaN where the map has nothing. Each voxel covers the pixels of its own width, and
  // voxels facing away are culled, so a wall's far side does not show through it.
  void render(const Eigen::Isometry3d& camera_from_world, double max_depth_m,
              PyramidLevel& view) const;
  size_t size() const { return voxels_.size(); }
  size_t memory_bytes() const;

 private:
  struct Voxel {
    Eigen::Vector3f position_sum = Eigen::Vector3f::Zero();
    Eigen::Vector3f normal_sum = Eigen::Vector3f::Zero();
    std::array<uint32_t, 3> rgb_sum{};
    uint32_t count = 0;
  };
  struct Surfel {
    Eigen::Vector3f position, normal;
  };  // a voxel's means, for render()
  double inv_voxel_;
  bool has_rgb_ = false;
  std::unordered_map<uint64_t, Voxel> voxels_;
  // Flat copy of the means, made by the first render() after a change: a relocalisation renders
  // the map some fifty times, and walking the hash (and dividing) each time cost most of it.
  mutable std::vector<Surfel> surfels_;
};

}  // namespace hida::tracking
