#include "motion_model.hpp"

#include <Eigen/Eigenvalues>

#include "hida/core/pose.hpp"

namespace hida::tracking {

namespace {

// Forgetting of the pivot fit per turning frame (~20 frames). The pivot is fixed in the camera
// frame, but a longer memory measured worse on the simulated spins.
constexpr double kPivotMemory = 0.95;
// The belt prior's weight (fit_pivot): some fifty frames of a brisk turn's (I - R)^2.
constexpr double kBeltPrior = 0.1;
// Horizontal speed (m/s) beyond which the wearer walks: the simulated walks go at 0.5-1 m/s,
// while the sway of a turn on the spot passed 0.1 m/s on a tuning spin (seed 208). Walks
// measured the same at 0.1 and 0.25.
constexpr double kWalkingSpeed = 0.25;

}  // namespace

// Least squares over the recent turns (I - R_k) pivot = t_k, plus a prior that holds while
// few turns have been seen and where sway beats them: a belt sits in front of the body, its
// vertical turning axis kBeltLever behind the camera (anthropometry: half a waist's depth).
// Only the horizontal part is held; the fit alone places the pivot along the vertical, which
// a pure turn cannot see (regularised towards the camera centre there). Held at the camera's
// height as well, the gyro's prediction across a blackout ended farther off; an inverted
// pendulum about the ankles measured worse on the spins.
void MotionModel::fit_pivot(const Eigen::Isometry3d& world_from_camera, const Eigen::Vector3d& up) {
  const Eigen::Vector3d a = world_from_camera.linear().transpose() * up;  // camera frame
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ() - a.z() * a;
  if (forward.norm() < 0.1) forward = Eigen::Vector3d::UnitZ();  // looking straight down
  const Eigen::Vector3d prior = -kBeltLever * forward.normalized();
  const Eigen::Matrix3d W = kBeltPrior * (Eigen::Matrix3d::Identity() - a * a.transpose());
  pivot = (pivot_A + W + 1e-5 * Eigen::Matrix3d::Identity()).ldlt().solve(pivot_b + W * prior);
  if (!pivot.allFinite() || pivot.norm() > 2.0) pivot = prior;
}

void MotionModel::update(const Eigen::Isometry3d& pose, const Eigen::Isometry3d& measured,
                         double dt, const Eigen::Vector3d& up) {
  const Eigen::Isometry3d delta = pose.inverse() * measured;
  const Eigen::AngleAxisd aa(delta.linear());
  const Eigen::Matrix3d M = Eigen::Matrix3d::Identity() - delta.linear();
  if (aa.angle() > 0.2 * kDeg) {
    pivot_A = kPivotMemory * pivot_A + M.transpose() * M;
    pivot_b = kPivotMemory * pivot_b + M.transpose() * delta.translation();
    fit_pivot(measured, up);
  }
  velocity_t = 0.5 * velocity_t + 0.5 * (delta.translation() - M * pivot) / dt;
  velocity_r = aa.angle() * aa.axis() / dt;
  const Eigen::Vector3d w = pose.linear() * (aa.angle() * aa.axis());
  if (w.norm() > 0) turn_moment += w * w.transpose() / w.norm();
}

Eigen::Isometry3d MotionModel::turn(double dt, bool have_gyro,
                                    const Eigen::Matrix3d& gyro_R) const {
  Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
  delta.linear() = have_gyro ? gyro_R : rotation_from_vector(velocity_r * dt);
  delta.translation() = (Eigen::Matrix3d::Identity() - delta.linear()) * pivot;
  return delta;
}

Eigen::Isometry3d MotionModel::predict(const Eigen::Isometry3d& pose, double dt, bool have_gyro,
                                       const Eigen::Matrix3d& gyro_R) const {
  Eigen::Isometry3d delta = turn(dt, have_gyro, gyro_R);
  delta.translation() += velocity_t * dt;
  return pose * delta;
}

Eigen::Isometry3d MotionModel::anchor(const Eigen::Isometry3d& pose, double dt, bool have_gyro,
                                      const Eigen::Matrix3d& gyro_R,
                                      const Eigen::Vector3d& up) const {
  Eigen::Isometry3d delta = turn(dt, have_gyro, gyro_R);
  const Eigen::Vector3d a = pose.linear().transpose() * up;  // camera frame
  const Eigen::Vector3d horizontal = velocity_t - velocity_t.dot(a) * a;
  if (horizontal.norm() > kWalkingSpeed) delta.translation() += horizontal * dt;
  return pose * delta;
}

// A jump beyond walking speed, or a turn the gyro did not feel, is a wrong minimum (a slide
// along a bare wall), not motion. Without a gyro a tracked frame may turn away from the
// constant-velocity guess by what a body turns in `elapsed_s` (120 deg/s, a brisk turn), a
// relocalised one by any yaw the hypotheses cover; either may move only by what a wearer on the
// spot sways and shuffles, beyond the turn's own swing about the pivot.
bool MotionModel::plausible(const Eigen::Isometry3d& measured, const Eigen::Isometry3d& predicted,
                            double elapsed_s, bool have_gyro, bool relocalising) const {
  Eigen::Isometry3d c = predicted.inverse() * measured;
  c.translation() -=
      (Eigen::Matrix3d::Identity() - c.linear()) * pivot;  // beyond a turn on the spot
  const double max_turn_deg = have_gyro      ? 1.5 + 2.0 * elapsed_s
                              : relocalising ? 360
                                             : 5 + 120 * elapsed_s;
  const double max_move_m = have_gyro      ? 0.015 + 0.25 * elapsed_s
                            : relocalising ? 0.05 + 0.1 * elapsed_s
                                           : 0.10 + 0.3 * elapsed_s;
  return c.translation().norm() < max_move_m && angle_of(c.linear()) < max_turn_deg * kDeg;
}

Eigen::Vector3d MotionModel::body_axis(const Eigen::Vector3d& up, bool gravity) const {
  if (gravity || turn_moment.trace() < 45 * kDeg) return up;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(turn_moment);
  const Eigen::Vector3d a = es.eigenvectors().col(2);
  return a.dot(up) < 0 ? -a : a;
}

Eigen::Isometry3d MotionModel::turned(const Eigen::Isometry3d& world_from_camera, double yaw,
                                      const Eigen::Vector3d& axis) const {
  Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
  turn.linear() =
      Eigen::AngleAxisd(yaw, world_from_camera.linear().transpose() * axis).toRotationMatrix();
  turn.translation() = (Eigen::Matrix3d::Identity() - turn.linear()) * pivot;
  return world_from_camera * turn;
}

}  // namespace hida::tracking
