// The tracker's keyframes: their pyramids (an LRU cache), the pose graph over them and the
// voxel map fused from them.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>
#include <Eigen/Geometry>

#include "hida/core/frame.hpp"
#include "hida/core/point_cloud.hpp"
#include "hida/tracking/tracking.hpp"
#include "pose_graph.hpp"
#include "pyramid.hpp"
#include "voxel_map.hpp"

namespace hida::tracking {

struct Keyframe {
  DepthFrame frame;  // as received: a few hundred kB, while its pyramid is ~10 MB
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  std::shared_ptr<const Pyramid> pyramid;  // null while evicted from the cache
  uint64_t last_used = 0;
};

struct KeyframeGraph {
  explicit KeyframeGraph(const Settings& s);

  // Pyramids carry one level more than ICP uses: 640x480 and up is tracked from half
  // resolution (its 2x2-averaged depth halves the range noise, and it is 4x cheaper), while the
  // full-resolution points go into the map.
  const int pyramid_depth;
  const int max_cached_keyframes;
  const double max_depth_m;
  mutable PyramidBuilder builder;  // map() rebuilds pyramids of evicted keyframes
  std::vector<Keyframe> keyframes;
  std::vector<PoseGraphEdge> edges;
  int loop_edges = 0;
  int reference = -1;  // the keyframe frames are tracked against
  uint64_t clock = 0;  // of the pyramid cache
  mutable VoxelMap map;
  mutable bool map_stale = false;  // keyframe poses moved since the map was fused

  Pyramid build(const DepthFrame& frame) { return builder.build(frame, pyramid_depth); }
  // Keyframe k's pyramid, rebuilt if it was evicted. Shared, so that an eviction while it is in
  // use cannot pull it away.
  std::shared_ptr<const Pyramid> pyramid_of(int k);

  // A new keyframe at `world_from_camera`, linked to the reference (`information`: of the pose
  // relative to it, see PoseGraphEdge), which it becomes.
  void add_keyframe(const DepthFrame& frame, Pyramid&& pyr,
                    const Eigen::Isometry3d& world_from_camera, const Matrix6d& information);
  bool connected(int a, int b) const;
  // Keyframe seeing most like `world_from_camera`: the smallest angle between the optical
  // axes, a metre of offset counting like 30 degrees. -1 if none within the limits.
  int nearest_keyframe(const Eigen::Isometry3d& world_from_camera, int exclude, double max_angle,
                       double max_dist) const;
  // Solves the pose graph (with the accelerometer's `intervals` when the world has `gravity`).
  void optimise(const std::vector<InertialInterval>& intervals, bool gravity);
  // Every keyframe moved by G (the world turned into a new one), and the map fused again.
  void move_world(const Eigen::Isometry3d& G);

  // The map as a camera at `world_from_camera` with `frame`'s pinhole would see it (the map as
  // last fused: see map_points()).
  void render_view(const PyramidLevel& frame, const Eigen::Isometry3d& world_from_camera,
                   PyramidLevel& view) const;
  size_t map_points() const;  // fuses the map again first where keyframes moved
  PointCloud fused_map() const;
  void refresh_map() const;
  size_t memory_bytes() const;  // keyframes, cached pyramids, edges and the map
};

}  // namespace hida::tracking
