// Trajectory error metrics (Sturm et al. 2012, "A benchmark for the evaluation of RGB-D SLAM
// systems": absolute trajectory error after alignment, relative pose error).
#include <numbers>
#include <algorithm>
#include <cmath>
#include <Eigen/Geometry>

#include "hida/tracking/tracking.hpp"

namespace hida::tracking {

namespace {

// Ground truth at time t: interpolated between the samples around it (slerp), or false when
// no sample lies within max_dt.
bool groundtruth_at(const std::vector<Pose>& gt, double t, double max_dt, Eigen::Isometry3d& out) {
  const auto it = std::lower_bound(gt.begin(), gt.end(), t,
                                   [](const Pose& p, double x) { return p.timestamp < x; });
  const Pose* after = it != gt.end() ? &*it : nullptr;
  const Pose* before = it != gt.begin() ? &*(it - 1) : nullptr;
  const bool near_after = after && after->timestamp - t <= max_dt;
  const bool near_before = before && t - before->timestamp <= max_dt;
  if (!near_after && !near_before) return false;
  if (!before || !after || after->timestamp - before->timestamp > 0.2) {
    out = near_after && (!near_before || after->timestamp - t < t - before->timestamp)
              ? after->world_from_sensor
              : before->world_from_sensor;
    return true;
  }
  const double span = after->timestamp - before->timestamp;
  const double a = span > 0 ? (t - before->timestamp) / span : 0.0;
  const Eigen::Quaterniond q0(before->world_from_sensor.linear()),
      q1(after->world_from_sensor.linear());
  out = Eigen::Isometry3d::Identity();
  out.linear() = q0.slerp(a, q1).toRotationMatrix();
  out.translation() = (1 - a) * before->world_from_sensor.translation() +
                      a * after->world_from_sensor.translation();
  return true;
}

double rotation_deg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() / kDeg; }

}  // namespace

TrajectoryError evaluate_trajectory(const std::vector<Pose>& estimate,
                                    const std::vector<Pose>& groundtruth, double max_dt_s) {
  TrajectoryError err;
  std::vector<Pose> gt = groundtruth;
  std::sort(gt.begin(), gt.end(),
            [](const Pose& a, const Pose& b) { return a.timestamp < b.timestamp; });
  std::vector<Eigen::Isometry3d> P, G;
  for (const Pose& e : estimate) {
    Eigen::Isometry3d g;
    if (!groundtruth_at(gt, e.timestamp, max_dt_s, g)) continue;
    P.push_back(e.world_from_sensor);
    G.push_back(g);
  }
  err.pairs = int(P.size());
  if (P.size() < 2) return err;

  // ATE: positions after the rigid motion that best maps the estimate onto the ground truth.
  Eigen::Matrix3Xd src(3, P.size()), dst(3, P.size());
  for (size_t i = 0; i < P.size(); ++i)
    src.col(Eigen::Index(i)) = P[i].translation(), dst.col(Eigen::Index(i)) = G[i].translation();
  const Eigen::Matrix4d align = Eigen::umeyama(src, dst, false);
  double se = 0;
  for (size_t i = 0; i < P.size(); ++i)
    se += ((align.topLeftCorner<3, 3>() * src.col(Eigen::Index(i)) + align.topRightCorner<3, 1>()) -
           dst.col(Eigen::Index(i)))
              .squaredNorm();
  err.ate_rmse_m = std::sqrt(se / double(P.size()));

  // RPE over consecutive pairs.
  double st = 0, sr = 0;
  for (size_t i = 0; i + 1 < P.size(); ++i) {
    const Eigen::Isometry3d E = (G[i].inverse() * G[i + 1]).inverse() * (P[i].inverse() * P[i + 1]);
    st += E.translation().squaredNorm();
    sr += std::pow(rotation_deg(E.linear()), 2);
  }
  err.rpe_trans_m = std::sqrt(st / double(P.size() - 1));
  err.rpe_rot_deg = std::sqrt(sr / double(P.size() - 1));

  // Drift of the last pose relative to the first, and its part about the vertical (ground
  // truth's z expressed in the last camera's frame): the twist angle 2 atan2(q.v . u, q.w).
  const Eigen::Isometry3d E =
      (G.front().inverse() * G.back()).inverse() * (P.front().inverse() * P.back());
  err.final_rot_error_deg = rotation_deg(E.linear());
  const Eigen::Vector3d u = G.back().linear().transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Quaterniond q(E.linear());
  double twist = 2 * std::atan2(q.vec().dot(u), q.w());
  if (twist > std::numbers::pi) twist -= 2 * std::numbers::pi;
  if (twist < -std::numbers::pi) twist += 2 * std::numbers::pi;
  err.final_yaw_error_deg = std::abs(twist) / kDeg;
  return err;
}

}  // namespace hida::tracking
