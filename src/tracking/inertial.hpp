// The IMU's part in tracking: the gyro's turn between frames, the accelerometer between
// keyframes for the pose graph, and the gravity-aligned world.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>
#include <Eigen/Geometry>

#include "hida/core/frame.hpp"
#include "pose_graph.hpp"

namespace hida::tracking {

struct Inertial {
  // The gyro integrator: the last sample's rate, held until the next, and the time integrated to.
  bool gyro_seen = false;
  Eigen::Vector3d gyro_hold = Eigen::Vector3d::Zero();
  int64_t gyro_time_ns = 0;

  // The accelerometer between consecutive keyframes, integrated in the older one's frame with
  // the tracked frames' rotations (pose graph's InertialInterval): what pins the slide along a
  // bare wall that depth cannot see. `open` runs from the newest keyframe; a gap in the samples
  // or a stretch before gravity was known leaves it out.
  std::vector<InertialInterval> intervals;
  InertialInterval open;
  int64_t open_start_ns = 0;
  bool open_valid = false;
  int64_t accel_time_ns = 0;
  Eigen::Matrix3d open_gyro = Eigen::Matrix3d::Identity();  // the gyro's turn since it began

  // Rotation of the camera from the previous frame to `t_ns` (previous_from_current), from the
  // gyro. False when no sample arrived in this interval.
  bool integrate_gyro(std::span<const ImuSample> imu, int64_t t_ns, Eigen::Matrix3d& R);

  // Adds the accelerometer samples of the frame interval from `previous_ns` (its rotation
  // `previous_rotation`) to `t_ns` (tracked at `world_from_camera`) to the open interval.
  // `gyro_turn`: integrate_gyro()'s rotation over it. `open_keyframe`: the pose of the keyframe
  // the open interval starts at, null before the first keyframe; `gravity`: the world is
  // gravity-aligned.
  void integrate_accel(std::span<const ImuSample> imu, const Eigen::Matrix3d& previous_rotation,
                       const Eigen::Isometry3d& world_from_camera, const Eigen::Matrix3d& gyro_turn,
                       int64_t previous_ns, int64_t t_ns, const Eigen::Isometry3d* open_keyframe,
                       bool gravity);

  // Keyframe `newest` (taken at `t_ns`, tracked at `newest_pose`) ends the open interval, kept
  // when it is whole and the gyro agrees with the tracked turn from `open_keyframe` (the pose of
  // keyframe open.from), and opens the next one (to be used once the world has `gravity`).
  void close_interval(int newest, int64_t t_ns, const Eigen::Isometry3d& open_keyframe,
                      const Eigen::Isometry3d& newest_pose, bool gravity);
};

// The turn G (about the first camera centre) from the world to the first camera's gravity-
// aligned frame, from the accelerometer's samples of one frame interval tracked at
// `world_from_camera`, the first camera's heading being `heading` (world frame). Nothing when
// the samples give no clean gravity.
std::optional<Eigen::Isometry3d> gravity_frame(std::span<const ImuSample> imu,
                                               const Eigen::Isometry3d& world_from_camera,
                                               const Eigen::Vector3d& heading);

}  // namespace hida::tracking
