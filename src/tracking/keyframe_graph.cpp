#include "keyframe_graph.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "hida/core/log.hpp"
#include "hida/core/pose.hpp"
#include "icp.hpp"

namespace hida::tracking {

KeyframeGraph::KeyframeGraph(const Settings& s)
    : pyramid_depth(s.pyramid_levels + 1),
      max_cached_keyframes(s.max_cached_keyframes),
      max_depth_m(s.max_depth_m),
      builder(s.min_depth_m, s.max_depth_m),
      map(s.map_voxel_m) {}

std::shared_ptr<const Pyramid> KeyframeGraph::pyramid_of(int k) {
  Keyframe& kf = keyframes[size_t(k)];
  kf.last_used = ++clock;
  if (!kf.pyramid)
    kf.pyramid = std::make_shared<const Pyramid>(builder.build(kf.frame, pyramid_depth));
  // Evict the least recently used pyramids beyond the budget (never the reference or the
  // first keyframe, which loop closure keeps coming back to). Also after add_keyframe, which
  // arrives with its pyramid built: without that, every keyframe's ~10 MB stayed.
  for (;;) {
    int cached = 0, oldest = -1;
    for (size_t i = 0; i < keyframes.size(); ++i) {
      if (!keyframes[i].pyramid) continue;
      ++cached;
      if (int(i) == k || int(i) == reference || i == 0) continue;
      if (oldest < 0 || keyframes[i].last_used < keyframes[size_t(oldest)].last_used)
        oldest = int(i);
    }
    if (cached <= max_cached_keyframes || oldest < 0) break;
    keyframes[size_t(oldest)].pyramid.reset();
  }
  return kf.pyramid;
}

void KeyframeGraph::add_keyframe(const DepthFrame& frame, Pyramid&& pyr,
                                 const Eigen::Isometry3d& world_from_camera,
                                 const Matrix6d& information) {
  Keyframe kf;
  kf.frame = frame;
  kf.world_from_camera = rigid(world_from_camera);
  kf.pyramid = std::make_shared<const Pyramid>(std::move(pyr));
  if (!map_stale) map.integrate(*kf.pyramid, world_from_camera);
  if (reference >= 0) {
    PoseGraphEdge e;
    e.from = reference;
    e.to = int(keyframes.size());
    e.from_T_to = keyframes[size_t(reference)].world_from_camera.inverse() * world_from_camera;
    e.information = information;
    edges.push_back(e);
  }
  keyframes.push_back(std::move(kf));
  reference = int(keyframes.size()) - 1;
  pyramid_of(reference);  // stamps it and applies the cache budget
}

bool KeyframeGraph::connected(int a, int b) const {
  for (const PoseGraphEdge& e : edges)
    if ((e.from == a && e.to == b) || (e.from == b && e.to == a)) return true;
  return false;
}

int KeyframeGraph::nearest_keyframe(const Eigen::Isometry3d& world_from_camera, int exclude,
                                    double max_angle, double max_dist) const {
  int best = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d axis = world_from_camera.linear().col(2);
  for (size_t k = 0; k < keyframes.size(); ++k) {
    if (int(k) == exclude) continue;
    const Eigen::Isometry3d& T = keyframes[k].world_from_camera;
    const double angle = std::acos(std::clamp(axis.dot(T.linear().col(2)), -1.0, 1.0));
    const double dist = (T.translation() - world_from_camera.translation()).norm();
    if (angle > max_angle || dist > max_dist) continue;
    const double cost = angle + dist * 30 * kDeg;
    if (cost < best_cost) best_cost = cost, best = int(k);
  }
  return best;
}

void KeyframeGraph::optimise(const std::vector<InertialInterval>& intervals, bool gravity) {
  std::vector<Eigen::Isometry3d> nodes;
  for (const Keyframe& kf : keyframes) nodes.push_back(kf.world_from_camera);
  InertialCalibration calibration;  // from the defaults each time: the prior stays put
  const double rms =
      optimise_pose_graph(nodes, edges, 10, intervals, gravity ? &calibration : nullptr);
  for (size_t k = 0; k < keyframes.size(); ++k) keyframes[k].world_from_camera = rigid(nodes[k]);
  map_stale = true;
  log::info("tracking: pose graph of %zu keyframes, %zu edges (%d loops), rms %.3f sigma",
            keyframes.size(), edges.size(), loop_edges, rms);
}

void KeyframeGraph::move_world(const Eigen::Isometry3d& G) {
  for (Keyframe& kf : keyframes) kf.world_from_camera = G * kf.world_from_camera;
  // Re-fused now, while there are a keyframe or two: left stale, the whole map was fused again
  // when the scan ended, while the wearer waits for the result.
  map_stale = map_stale || !keyframes.empty();
  refresh_map();
}

void KeyframeGraph::render_view(const PyramidLevel& frame,
                                const Eigen::Isometry3d& world_from_camera,
                                PyramidLevel& view) const {
  view.width = frame.width, view.height = frame.height;
  view.fx = frame.fx, view.fy = frame.fy, view.cx = frame.cx, view.cy = frame.cy;
  map.render(world_from_camera.inverse(), max_depth_m, view);
}

size_t KeyframeGraph::map_points() const {
  refresh_map();
  return map.size();
}

PointCloud KeyframeGraph::fused_map() const {
  refresh_map();
  return map.cloud();
}

void KeyframeGraph::refresh_map() const {
  if (map_stale) {
    map.clear();
    for (const Keyframe& kf : keyframes) {
      if (kf.pyramid) map.integrate(*kf.pyramid, kf.world_from_camera);
      else map.integrate(builder.build(kf.frame, 2), kf.world_from_camera);
    }
    map_stale = false;
  }
}

size_t KeyframeGraph::memory_bytes() const {
  size_t b = map.memory_bytes() + edges.capacity() * sizeof(PoseGraphEdge);
  for (const Keyframe& kf : keyframes) {
    b += kf.frame.depth.capacity() * 2 + kf.frame.rgb.capacity();
    if (kf.pyramid) b += kf.pyramid->memory_bytes();
  }
  return b;
}

}  // namespace hida::tracking
