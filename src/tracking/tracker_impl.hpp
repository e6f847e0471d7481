// Tracker::Impl: the tracker's state and the loop over its parts, shared by tracker.cpp (the
// tracking loop, keyframe selection, loop closure) and relocalise.cpp (recovery from a loss).
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <vector>
#include <Eigen/Geometry>

#include "hida/tracking/tracking.hpp"
#include "icp.hpp"
#include "inertial.hpp"
#include "keyframe_graph.hpp"
#include "motion_model.hpp"
#include "pose_graph.hpp"
#include "pyramid.hpp"

namespace hida::tracking {

struct FrameRecord {
  double timestamp = 0;
  int keyframe = -1;  // pose = keyframe pose * relative, or `relative` alone when -1
  Eigen::Isometry3d relative = Eigen::Isometry3d::Identity();
  bool lost = false;
};

struct Tracker::Impl {
  explicit Impl(const Settings& c) : cfg(c), graph(c) {}

  Settings cfg;
  KeyframeGraph graph;
  MotionModel motion;
  Inertial inertial;
  std::vector<FrameRecord> frames;

  // World state.
  bool started = false, gravity = false, lost_mode = false;
  Eigen::Vector3d up = -Eigen::Vector3d::UnitY();  // world up (first camera frame: -y)
  Eigen::Vector3d heading0 = Eigen::Vector3d::UnitZ();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  int64_t first_time_ns = 0, last_time_ns = 0, last_good_ns = 0;
  int64_t last_map_search_ns = std::numeric_limits<int64_t>::min() / 2;
  bool have_gyro_now = false;  // this frame's turn is the gyro's

  Quality quality;
  Coverage coverage;

  // tracker.cpp
  Pose track(const DepthFrame& frame, std::span<const ImuSample> imu);
  void close_loop();
  IcpOptions icp_options(const Pyramid& src) const;
  IcpOptions icp_options_at(const Pyramid& src, const Eigen::Isometry3d& world_from_target) const;
  bool good(const IcpResult& r) const;
  void adopt_gravity(std::span<const ImuSample> imu);
  void update_coverage(bool tracked);
  void add_keyframe(const DepthFrame& frame, Pyramid&& pyr,
                    const Eigen::Isometry3d& world_from_camera,
                    const Matrix6d& information = measurement_information_blind());
  void manage_keyframes(const DepthFrame& frame, Pyramid& src, const IcpResult& r);

  // relocalise.cpp: the frame against the keyframes, else against views of the fused map, each
  // answer checked against the map.
  bool relocalise(const Pyramid& src, const Eigen::Isometry3d& predicted, int64_t t_ns,
                  IcpResult& out);
  bool relocalise_in_map(const Pyramid& src, const Eigen::Isometry3d& held, int64_t t_ns,
                         IcpResult& out);
  bool agrees_with_map(const Pyramid& src, const Eigen::Isometry3d& pose);
};

}  // namespace hida::tracking
