// The motion model of a belt-worn camera: it turns about the wearer's body, and walks.
#pragma once

#include <Eigen/Geometry>

namespace hida::tracking {

// The rotations every part of the tracker speaks: the angle of R, and exp of a rotation vector.
inline double angle_of(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

inline Eigen::Matrix3d rotation_from_vector(const Eigen::Vector3d& w) {
  const double a = w.norm();
  return a > 0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

// Metres from the camera back to the body's turning axis.
inline constexpr double kBeltLever = 0.15;

// A belt-worn camera turns about the wearer's body: the point `pivot` (camera frame) stays put,
// so a turn R moves the camera by t = (I - R) pivot. The pivot is the least-squares fit of the
// recent good frames (exponentially forgotten); what that leaves is walking, a smoothed
// velocity. Depth-only ICP cannot see a slide along a bare wall and floor, and there the model
// is what the prediction keeps (anchor()): the turn on the spot, and the stride while walking.
// `up` (world frame) is the world's up as the tracker knows it: gravity's, or the first camera's
// -y.
struct MotionModel {
  Eigen::Matrix3d pivot_A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d pivot_b = Eigen::Vector3d::Zero(), pivot{0, 0, -kBeltLever};
  Eigen::Vector3d velocity_t = Eigen::Vector3d::Zero();  // m/s beyond the turn, camera frame
  Eigen::Vector3d velocity_r = Eigen::Vector3d::Zero();  // rad/s, camera frame
  // Moment of the tracked turns, sum w w^T / |w| over the frames' world rotation vectors (its
  // trace: the angle turned): its principal axis is the wearer's vertical, which the first
  // camera's -y (the world's up without an IMU) misses by the belt camera's pitch.
  Eigen::Matrix3d turn_moment = Eigen::Matrix3d::Zero();

  // Solves for the pivot, the prior's axis along `up` seen from `world_from_camera`.
  void fit_pivot(const Eigen::Isometry3d& world_from_camera, const Eigen::Vector3d& up);
  // A good frame measured at `measured` after `pose` (the previous frame's), `dt` later.
  void update(const Eigen::Isometry3d& pose, const Eigen::Isometry3d& measured, double dt,
              const Eigen::Vector3d& up);
  void stop() { velocity_t.setZero(), velocity_r.setZero(); }

  // The pose `dt` after `pose`: the gyro's rotation `gyro_R` when `have_gyro`, else constant
  // angular velocity; the turn's translation (I - R) pivot, plus the smoothed walking velocity.
  // ICP starts there.
  Eigen::Isometry3d predict(const Eigen::Isometry3d& pose, double dt, bool have_gyro,
                            const Eigen::Matrix3d& gyro_R) const;
  // Where ICP holds the directions the geometry leaves free: the same turn, and the walking
  // velocity's horizontal part (across `up`, world frame) only while the wearer walks. On the
  // spot the velocity is sway, and kept there it would be measured back by the next frame and
  // slide on for ever; but held still, a walk past a bare wall and floor lost the stride (18 cm
  // in 0.6 s on a tuning walk). Nor is the height carried on: the smoothed velocity's vertical
  // part is the belt's bob, a step's +-2 cm swing that it extrapolates the wrong way.
  Eigen::Isometry3d anchor(const Eigen::Isometry3d& pose, double dt, bool have_gyro,
                           const Eigen::Matrix3d& gyro_R, const Eigen::Vector3d& up) const;

  // Whether `measured` is motion from `predicted`, not a wrong minimum. `elapsed_s`: since the
  // last good frame; `have_gyro`: the prediction turned with the gyro.
  bool plausible(const Eigen::Isometry3d& measured, const Eigen::Isometry3d& predicted,
                 double elapsed_s, bool have_gyro, bool relocalising = false) const;

  // The body's vertical (world frame): gravity's where known, else the axis of the turns
  // tracked so far once they add up to 45 degrees, else the first camera's up.
  Eigen::Vector3d body_axis(const Eigen::Vector3d& up, bool gravity) const;

  // `world_from_camera` turned by `yaw` about the body's vertical `axis` (world frame, see
  // body_axis()) through the pivot.
  Eigen::Isometry3d turned(const Eigen::Isometry3d& world_from_camera, double yaw,
                           const Eigen::Vector3d& axis) const;

 private:
  // The camera's motion over `dt` from the turn alone: its rotation and (I - R) pivot.
  Eigen::Isometry3d turn(double dt, bool have_gyro, const Eigen::Matrix3d& gyro_R) const;
};

}  // namespace hida::tracking
