#include "inertial.hpp"

#include <algorithm>
#include <numbers>

#include "motion_model.hpp"

namespace hida::tracking {

namespace {

// Largest disagreement between the gyro's and the tracked turn over a keyframe interval for its
// accelerometer term to be used (the gyro's bias turns it by 0.3 degrees in 1.5 s at most).
constexpr double kInertialMaxSlip = 0.75 * std::numbers::pi / 180;

}  // namespace

// R <- R exp(omega dt) per sample interval, trapezoidal omega (the body-frame rate integrates on
// the right).
bool Inertial::integrate_gyro(std::span<const ImuSample> imu, int64_t t_ns, Eigen::Matrix3d& R) {
  R.setIdentity();
  bool any = false;
  for (const ImuSample& s : imu) {
    if (!s.gyro.allFinite()) continue;
    const Eigen::Vector3d w = s.gyro.cast<double>();
    if (!gyro_seen || s.timestamp_ns - gyro_time_ns > 500'000'000) {  // first sample or a gap
      gyro_seen = true;
      gyro_hold = w;
      gyro_time_ns = std::max(s.timestamp_ns, gyro_time_ns);
      continue;
    }
    if (s.timestamp_ns <= gyro_time_ns) continue;
    const double dt = double(s.timestamp_ns - gyro_time_ns) * 1e-9;
    R = R * rotation_from_vector(0.5 * (gyro_hold + w) * dt);
    gyro_hold = w;
    gyro_time_ns = s.timestamp_ns;
    any = true;
  }
  if (any && t_ns > gyro_time_ns && t_ns - gyro_time_ns < 100'000'000) {
    R = R * rotation_from_vector(gyro_hold * (double(t_ns - gyro_time_ns) * 1e-9));
    gyro_time_ns = t_ns;
  }
  return any;
}

// Each sample holds for the time since the one before (5 ms at 200 Hz); its rotation is
// interpolated between the previous frame's and this one's. The gyro's turn is kept for the
// interval's slip check.
void Inertial::integrate_accel(std::span<const ImuSample> imu,
                               const Eigen::Matrix3d& previous_rotation,
                               const Eigen::Isometry3d& world_from_camera,
                               const Eigen::Matrix3d& gyro_turn, int64_t previous_ns, int64_t t_ns,
                               const Eigen::Isometry3d* open_keyframe, bool gravity) {
  open_gyro = open_gyro * gyro_turn;
  if (!gravity || !open_keyframe) open_valid = false;
  const Eigen::Quaterniond q0(previous_rotation), q1(world_from_camera.linear());
  const Eigen::Matrix3d from_world = !open_keyframe
                                         ? Eigen::Matrix3d(Eigen::Matrix3d::Identity())
                                         : Eigen::Matrix3d(open_keyframe->linear().transpose());
  for (const ImuSample& s : imu) {
    if (!s.accel.allFinite() || s.timestamp_ns <= accel_time_ns) continue;
    const int64_t step_ns = s.timestamp_ns - accel_time_ns;
    accel_time_ns = s.timestamp_ns;
    if (step_ns > 20'000'000) open_valid = false;  // a gap (or the first sample): incomplete
    if (!open_valid || s.timestamp_ns <= open_start_ns) continue;
    const double alpha = std::clamp(
        1.0 - double(t_ns - s.timestamp_ns) / std::max(1.0, double(t_ns - previous_ns)), 0.0, 1.0);
    const Eigen::Matrix3d R = from_world * q0.slerp(alpha, q1).toRotationMatrix();
    const double h = double(step_ns) * 1e-9, u = double(s.timestamp_ns - open_start_ns) * 1e-9;
    const Eigen::Vector3d Rf = R * s.accel.cast<double>();
    open.Rf += h * Rf, open.uRf += h * u * Rf;
    open.R += h * R, open.uR += h * u * R;
  }
}

void Inertial::close_interval(int newest, int64_t t_ns, const Eigen::Isometry3d& open_keyframe,
                              const Eigen::Isometry3d& newest_pose, bool gravity) {
  if (newest > 0 && open_valid) {
    // The gyro's turn over the interval must match the tracked one: where ICP slipped (a view
    // of one plane), the rotations the integrals used are off, and so would the term be.
    const Eigen::Matrix3d tracked_turn = open_keyframe.linear().transpose() * newest_pose.linear();
    if (angle_of(open_gyro.transpose() * tracked_turn) < kInertialMaxSlip) {
      open.to = newest;
      open.dt = double(t_ns - open_start_ns) * 1e-9;
      intervals.push_back(open);
    }
  }
  open = {};
  open_gyro.setIdentity();
  open.from = newest;
  open_start_ns = t_ns;
  open_valid = gravity;
}

// World = the first camera's gravity-aligned frame: rows of its rotation are the first heading
// (optical axis on the floor), up x heading (left) and up. The accelerometer's mean over the
// samples of one frame interval (at rest or walking, the specific force is gravity plus a
// little) gives up.
std::optional<Eigen::Isometry3d> gravity_frame(std::span<const ImuSample> imu,
                                               const Eigen::Isometry3d& world_from_camera,
                                               const Eigen::Vector3d& heading) {
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();
  int n = 0;
  for (const ImuSample& s : imu)
    if (s.accel.allFinite()) accel += s.accel.cast<double>(), ++n;
  if (n == 0) return std::nullopt;
  accel /= n;
  // Far from rest: no clean gravity.
  if (accel.norm() < 7 || accel.norm() > 12.5) return std::nullopt;
  const Eigen::Vector3d up_w = world_from_camera.linear() * accel.normalized();
  Eigen::Vector3d fwd = heading - heading.dot(up_w) * up_w;  // first optical axis
  if (fwd.norm() < 0.1) return std::nullopt;                 // looking straight up or down
  fwd.normalize();
  Eigen::Isometry3d G = Eigen::Isometry3d::Identity();  // about the first camera centre
  G.linear().row(0) = fwd.transpose();
  G.linear().row(1) = up_w.cross(fwd).transpose();
  G.linear().row(2) = up_w.transpose();
  return G;
}

}  // namespace hida::tracking
