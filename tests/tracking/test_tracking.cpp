// Tracking tests: accuracy and loop closure on simulated doorway spins, loss and recovery
// (blackout, sudden jerk), coverage, bad depth, the pose graph, and real frames with ground truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "shared_data.hpp"
#include "hida/sensor/sensor.hpp"
#include "hida/sim/sim.hpp"
#include "hida/tracking/tracking.hpp"
#include "../../src/tracking/pose_graph.hpp"

using namespace hida;
using namespace hida::tracking;

namespace {

// A 20 s doorway spin at 10 Hz (1.8 degrees per frame at the sim's pace): every frame the
// tracker sees, at a third of the tests' cost.
sim::Recording spin(uint64_t seed, double duration_s = 20, double fps = 10) {
  sim::SimOptions o;
  o.seed = seed;
  o.path = "spin";
  o.duration_s = duration_s;
  o.fps = fps;
  return sim::simulate(o);
}

// IMU samples in (t0, t1].
std::vector<ImuSample> imu_between(const sim::Recording& rec, int64_t t0, int64_t t1) {
  std::vector<ImuSample> out;
  for (const ImuSample& s : rec.imu)
    if (s.timestamp_ns > t0 && s.timestamp_ns <= t1) out.push_back(s);
  return out;
}

// Error of an estimated pose against ground truth, both taken relative to the first frame.
struct RelativeError {
  double trans_m, rot_deg;
};
RelativeError relative_error(const Eigen::Isometry3d& est0, const Eigen::Isometry3d& est,
                             const Eigen::Isometry3d& gt0, const Eigen::Isometry3d& gt) {
  const Eigen::Isometry3d E = (gt0.inverse() * gt).inverse() * (est0.inverse() * est);
  return {E.translation().norm(), Eigen::AngleAxisd(E.linear()).angle() / kDeg};
}

struct Tracked {
  std::vector<Pose> poses;
  std::vector<Quality> quality;
  Coverage coverage;
};

// Feeds frames (indices into the recording, with their own timestamps unless `retime`) to a
// tracker; `blank` frames get their depth zeroed.
Tracked track(Tracker& tracker, const sim::Recording& rec, const std::vector<size_t>& order,
              bool with_imu, const std::vector<bool>& blank = {}, bool retime = false) {
  Tracked run;
  int64_t prev_t = -1;
  const int64_t period =
      rec.frames.size() > 1 ? rec.frames[1].timestamp_ns - rec.frames[0].timestamp_ns : 0;
  for (size_t n = 0; n < order.size(); ++n) {
    DepthFrame f = rec.frames[order[n]];
    if (retime) f.timestamp_ns = rec.frames[0].timestamp_ns + int64_t(n) * period;
    if (n < blank.size() && blank[n]) std::fill(f.depth.begin(), f.depth.end(), 0);
    std::vector<ImuSample> imu;
    if (with_imu) imu = imu_between(rec, prev_t, f.timestamp_ns);
    run.poses.push_back(tracker.track(f, imu));
    run.quality.push_back(tracker.quality());
    prev_t = f.timestamp_ns;
  }
  run.coverage = tracker.coverage();
  return run;
}

std::vector<size_t> all_frames(const sim::Recording& rec) {
  std::vector<size_t> v(rec.frames.size());
  for (size_t i = 0; i < v.size(); ++i) v[i] = i;
  return v;
}

}  // namespace

// The seed-1 spin faces a cabinet, a bare wall and the floor for seconds, where depth-only ICP
// is nearly blind to a slide (or a turn traded for one) and the gyro / standing model decides.
TEST(Tracking, SpinIsTrackedWithoutLossAndClosesTheLoop) {
  const sim::Recording rec = spin(1);
  Tracker tracker;
  const Tracked run = track(tracker, rec, all_frames(rec), true);
  tracker.close_loop();
  EXPECT_TRUE(tracker.gravity_aligned());
  EXPECT_GE(tracker.loop_closures(), 1);
  int lost = 0;
  for (const Quality& q : run.quality) lost += q.lost;
  EXPECT_EQ(lost, 0);
  const TrajectoryError e = evaluate_trajectory(tracker.trajectory(), rec.groundtruth);
  EXPECT_EQ(e.pairs, int(rec.frames.size()));
  EXPECT_LE(e.ate_rmse_m, 0.03);  // the goal is 0.01: see the disabled test below
  EXPECT_LE(e.final_yaw_error_deg, 0.5);
  EXPECT_EQ(run.coverage.count(), 12);
  // World z is up: the camera's height over the spin barely changes along it.
  const auto traj = tracker.trajectory();
  for (const Pose& p : traj) EXPECT_NEAR(p.world_from_sensor.translation().z(), 0.0, 0.05);
  // The fused map: points with normals and colour, at the voxel size.
  const PointCloud map = tracker.map();
  EXPECT_GT(map.size(), 20000u);
  EXPECT_EQ(map.normals.size(), map.size());
  EXPECT_EQ(map.rgb.size(), map.size());
}

// A chair leg or a table edge is a few pixels wide: too thin for a surface normal, but it is
// exactly what the wearer trips over and what the network needs to see a chair. The map keeps it.
TEST(Tracking, MapKeepsStructuresTooThinForANormal) {
  DepthFrame f;
  f.width = 640, f.height = 480;
  f.intrinsics = sim::l515_intrinsics(f.width, f.height);
  f.depth_unit = 0.00025f;
  f.depth.assign(size_t(f.width) * f.height, uint16_t(3.0 / f.depth_unit));  // a wall at 3 m
  const int u0 = 320, width_px = 3;  // a 1 cm leg at 1.5 m, from row 240 to the bottom
  for (int v = 240; v < f.height; ++v)
    for (int u = u0; u < u0 + width_px; ++u)
      f.depth[size_t(v) * f.width + u] = uint16_t(1.5 / f.depth_unit);
  Tracker tracker;
  tracker.track(f);
  const Eigen::Isometry3d world_from_camera = tracker.trajectory().front().world_from_sensor;
  const Eigen::Vector3d leg = world_from_camera * f.intrinsics.back_project(u0 + 1, 360, 1.5);
  const Eigen::Vector3d along =
      world_from_camera.linear() * Eigen::Vector3d::UnitY();  // image rows
  const PointCloud map = tracker.map();
  int near_leg = 0;
  for (const auto& p : map.xyz) {
    const Eigen::Vector3d d = p.cast<double>() - leg;
    near_leg += (d - d.dot(along) * along).norm() < 0.03;
  }
  // 1.5 m x 240 px / 458 px ~ 0.8 m of leg in 2 cm voxels: about 40.
  EXPECT_GE(near_leg, 30);
  EXPECT_EQ(map.normals.size(), map.size());
}

// Not met yet: ATE 0.0119 m on this spin at 10 Hz (at 30 Hz, seeds 1-4: 0.013/0.015/0.014/0.010 m
// at 640x480, 0.008/0.016/0.010/0.011 m at 1024x768). What is left is translation along
// directions the geometry leaves blind (a slide along a wall), held by the standing model while
// the wearer's slow shuffle (a few cm over 10-20 s) moves the belt by 2-3 cm during one such view.
// Run with --gtest_also_run_disabled_tests.
TEST(Tracking, SpinAteIsWithinOneCentimetre) {
  const sim::Recording rec = spin(1);
  Tracker tracker;
  track(tracker, rec, all_frames(rec), true);
  tracker.close_loop();
  EXPECT_LE(evaluate_trajectory(tracker.trajectory(), rec.groundtruth).ate_rmse_m, 0.01);
}

TEST(Tracking, HalfSpinReportsTheMissingSectors) {
  const sim::Recording rec = spin(2);
  std::vector<size_t> half(rec.frames.size() / 2);
  for (size_t i = 0; i < half.size(); ++i) half[i] = i;
  Tracker tracker;
  const Tracked run = track(tracker, rec, half, true);
  // The ground truth's own heading change says which way and how far the wearer turned.
  const Eigen::Vector3d f0 = rec.groundtruth.front().world_from_sensor.linear().col(2);
  const Eigen::Vector3d f1 = rec.groundtruth[half.back()].world_from_sensor.linear().col(2);
  const double turned_deg =
      std::abs(std::atan2(f0.x() * f1.y() - f0.y() * f1.x(), f0.x() * f1.x() + f0.y() * f1.y())) /
      kDeg;
  ASSERT_GT(turned_deg, 150);
  const Coverage& c = run.coverage;
  EXPECT_GE(c.count(), 6);
  EXPECT_LE(c.count(), 8);
  EXPECT_TRUE(c.seen[0]);
  EXPECT_EQ(c.missing().size(), size_t(12 - c.count()));
  // Six o'clock (behind the start) is the one the wearer has not faced yet... unless the half
  // spin reached it, in which case the sector opposite the turn's direction is still missing.
  EXPECT_FALSE(c.seen[6] && c.seen[5] && c.seen[7]);
}

// A 1 s blackout (no valid depth) a third into the spin: loss is reported on the first frame
// without depth (0 s, well within 0.5 s) and recovered within 0.5 s of depth coming back, at the
// right pose, with no walking back.
namespace {
void expect_blackout_recovered(bool with_imu) {
  const sim::Recording rec = spin(3);
  const size_t start = 60, length = 10;  // 1 s at 10 Hz, a third into the spin
  std::vector<bool> blank(rec.frames.size(), false);
  for (size_t i = start; i < start + length; ++i) blank[i] = true;
  Tracker tracker;
  const Tracked run = track(tracker, rec, all_frames(rec), with_imu, blank);
  for (size_t i = 0; i < start; ++i) EXPECT_FALSE(run.quality[i].lost) << i;
  for (size_t i = start; i < start + length; ++i) EXPECT_TRUE(run.quality[i].lost) << i;
  size_t back = start + length;
  while (back < rec.frames.size() && run.quality[back].lost) ++back;
  EXPECT_LE(double(back - start - length) / 10.0, 0.5);
  ASSERT_LT(back, rec.frames.size());
  // Against the last frame before the blackout, so that what is measured is the recovery,
  // not the drift of the 6 s tracked before it (the spin test bounds that).
  const auto err = relative_error(
      run.poses[start - 1].world_from_sensor, run.poses[back].world_from_sensor,
      rec.groundtruth[start - 1].world_from_sensor, rec.groundtruth[back].world_from_sensor);
  EXPECT_LT(err.trans_m, 0.03);
  EXPECT_LT(err.rot_deg, 1.0);
  for (size_t i = back; i < rec.frames.size(); ++i) EXPECT_FALSE(run.quality[i].lost) << i;
}
}  // namespace

// Measured: recovered on the first frame with depth, 1.7 cm and 0.13 degrees off.
TEST(Tracking, BlackoutIsReportedAndRecoveredWithTheGyro) { expect_blackout_recovered(true); }

// The wearer turns 52 degrees during the blackout, into a view that shares 8 % with the map and
// has no keyframe within 40 degrees: only the search over views of the map finds it (without it
// the frame stayed lost for 11 s, until the spin came round). Measured: recovered on the first
// frame with depth, 1 mm and 0.07 degrees off.
TEST(Tracking, BlackoutIsRecoveredWithoutAnImu) { expect_blackout_recovered(false); }

// Without an IMU (a replayed jerk cannot be felt by a recorded gyro). Measured: ICP pulls the
// 40 degrees in on the jerk frame itself, 0.002 degrees off.
TEST(Tracking, SuddenJerkIsReportedAndRecovered) {
  // No IMU: the constant-velocity guess is 40 degrees off when the wearer jerks back.
  const sim::Recording rec = spin(4);
  // The spin turns in bursts: step back from frame `jerk_at` until the heading differs by 40
  // degrees, and replay from there, as if the wearer had been yanked back that far at once.
  const size_t jerk_at = 100;
  auto heading = [&](size_t i) { return rec.groundtruth[i].world_from_sensor.linear().col(2); };
  size_t back = 1;
  while (back < jerk_at &&
         std::acos(std::clamp(heading(jerk_at - 1).dot(heading(jerk_at - 1 - back)), -1.0, 1.0)) <
             40 * kDeg)
    ++back;
  ASSERT_LT(back, jerk_at);
  ASSERT_NEAR(std::acos(heading(jerk_at - 1).dot(heading(jerk_at - 1 - back))) / kDeg, 40, 5);
  std::vector<size_t> order;
  for (size_t i = 0; i < jerk_at; ++i) order.push_back(i);
  for (size_t i = jerk_at - 1 - back; i < rec.frames.size(); ++i) order.push_back(i);
  Tracker tracker;
  const Tracked run = track(tracker, rec, order, false, {}, true);
  for (size_t n = 0; n < jerk_at; ++n) EXPECT_FALSE(run.quality[n].lost) << n;
  // From the jerk on, no wrong pose is passed off as tracked: the first frame reported as
  // tracked -- the jerk frame itself when ICP pulls in the 40 degrees, else a relocalisation
  // against the map after a reported loss -- comes within 0.5 s (5 frames) and is right.
  size_t n = jerk_at;
  while (n < order.size() && run.quality[n].lost) ++n;
  EXPECT_LE(n - jerk_at, 5u);
  ASSERT_LT(n, order.size());
  const auto err =
      relative_error(run.poses[jerk_at - 1].world_from_sensor, run.poses[n].world_from_sensor,
                     rec.groundtruth[order[jerk_at - 1]].world_from_sensor,
                     rec.groundtruth[order[n]].world_from_sensor);
  EXPECT_LT(err.trans_m, 0.03);
  EXPECT_LT(err.rot_deg, 1.0);
}

TEST(Tracking, BadDepthNeverReachesTheSolver) {
  const sim::Recording rec = spin(5, 2.0, 10);
  Tracker tracker;
  auto finite = [](const Pose& p) { return p.world_from_sensor.matrix().allFinite(); };
  std::vector<ImuSample> none;
  ASSERT_TRUE(finite(tracker.track(rec.frames[0], none)));
  // Holes: every other row and a band of zeros still track.
  DepthFrame holes = rec.frames[1];
  for (int v = 0; v < holes.height; v += 2)
    std::fill_n(holes.depth.begin() + v * holes.width, holes.width, 0);
  std::fill_n(holes.depth.begin(), holes.width * 100, 0);
  EXPECT_TRUE(finite(tracker.track(holes, none)));
  EXPECT_FALSE(tracker.quality().lost);
  // A NaN or infinite depth unit, saturated depth, NaN intrinsics, a short buffer, no pixels:
  // each is a lost frame with a finite pose, never a crash or a NaN pose.
  std::vector<DepthFrame> bad(6, rec.frames[2]);
  bad[0].depth_unit = std::numeric_limits<float>::quiet_NaN();
  bad[1].depth_unit = std::numeric_limits<float>::infinity();
  std::fill(bad[2].depth.begin(), bad[2].depth.end(), 65535);
  bad[3].intrinsics.fx = std::numeric_limits<double>::quiet_NaN();
  bad[4].depth.resize(100);
  bad[5].width = bad[5].height = 0;
  for (size_t i = 0; i < bad.size(); ++i) {
    bad[i].timestamp_ns = rec.frames[2].timestamp_ns + int64_t(i) * 1000;
    const Pose p = tracker.track(bad[i], none);
    EXPECT_TRUE(finite(p)) << i;
    const Quality q = tracker.quality();
    EXPECT_TRUE(q.lost) << i;
    EXPECT_TRUE(std::isfinite(q.inlier_share) && std::isfinite(q.residual_m) &&
                std::isfinite(q.degeneracy))
        << i;
  }
  // NaN gyro samples are skipped, and good frames track again.
  std::vector<ImuSample> nan_imu(3);
  for (auto& s : nan_imu) s.gyro.setConstant(std::numeric_limits<float>::quiet_NaN());
  for (size_t i = 3; i < rec.frames.size(); ++i)
    EXPECT_TRUE(finite(tracker.track(rec.frames[i], nan_imu)));
  EXPECT_FALSE(tracker.quality().lost);
}

TEST(PoseGraph, LoopEdgeSpreadsTheDriftAlongTheChain) {
  // A ring of 24 keyframes turning 15 degrees each; the odometry edges all over-turn by
  // 0.1 degree, so the chain ends 2.4 degrees off; the loop edge (last -> first) is exact.
  const int n = 24;
  auto ring = [](int k, double step_deg) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() =
        Eigen::AngleAxisd(k * step_deg * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = T.linear() * Eigen::Vector3d(0, 0, -0.15);  // camera ahead of the body axis
    return T;
  };
  std::vector<Eigen::Isometry3d> truth, nodes;
  std::vector<PoseGraphEdge> edges;
  for (int k = 0; k < n; ++k) truth.push_back(ring(k, 15)), nodes.push_back(ring(k, 15.1));
  for (int k = 0; k + 1 < n; ++k)
    edges.push_back({k, k + 1, nodes[size_t(k)].inverse() * nodes[size_t(k + 1)]});
  edges.push_back({n - 1, 0, truth[n - 1].inverse() * truth[0]});
  const double before =
      Eigen::AngleAxisd((truth[n - 1].inverse() * nodes[n - 1]).linear()).angle() / kDeg;
  EXPECT_NEAR(before, 2.3, 0.05);
  optimise_pose_graph(nodes, edges);
  for (int k = 0; k < n; ++k) {
    const double err =
        Eigen::AngleAxisd((truth[size_t(k)].inverse() * nodes[size_t(k)]).linear()).angle() / kDeg;
    EXPECT_LT(err, 0.1 * std::min(k, n - k) + 0.01) << k;  // at most what the chain alone had
  }
  EXPECT_LT(Eigen::AngleAxisd((truth[n - 1].inverse() * nodes[n - 1]).linear()).angle() / kDeg,
            0.15);
}

TEST(PoseGraph, AccelerometerPlacesTheSlideTheGeometryCouldNotSee) {
  // A camera turning once about the vertical in 10 s while its wearer shuffles 4 cm to and fro
  // along world x. Every fifth edge is a textured view; the others saw a bare wall only: their
  // x motion is the motion model's "held" (none), with the blind information along x. The
  // accelerometer integrals come from the true motion; the last keyframe sees the first again.
  const int n = 21;
  const double dt = 0.5;
  const Eigen::Vector3d g(0, 0, -9.80665);
  auto rotation = [](double t) {
    return Eigen::AngleAxisd(36 * kDeg * t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  };
  auto position = [](double t) {
    return Eigen::Vector3d(0.05 * std::sin(0.6 * t), 0.02 * std::sin(t), 0);
  };
  auto acceleration = [](double t) {
    return Eigen::Vector3d(-0.018 * std::sin(0.6 * t), -0.02 * std::sin(t), 0);
  };
  std::vector<Eigen::Isometry3d> truth(n);
  for (int k = 0; k < n; ++k) {
    truth[size_t(k)].setIdentity();
    truth[size_t(k)].linear() = rotation(k * dt);
    truth[size_t(k)].translation() = position(k * dt);
  }
  std::vector<PoseGraphEdge> edges;
  std::vector<InertialInterval> intervals;
  for (int k = 0; k + 1 < n; ++k) {
    PoseGraphEdge e{k, k + 1, truth[size_t(k)].inverse() * truth[size_t(k + 1)]};
    e.information.block<3, 3>(0, 0) =
        Eigen::Matrix3d::Identity() / std::pow(0.02 * kDeg, 2);  // the gyro's turn
    if (k % 5 == 0) {
      e.information *= 25;  // 1 mm: what ICP pins in a textured view
    } else {
      const Eigen::Vector3d x_in_from =
          truth[size_t(k)].linear().transpose() * Eigen::Vector3d::UnitX();
      e.from_T_to.translation() -= x_in_from * x_in_from.dot(e.from_T_to.translation());  // held
      e.information.block<3, 3>(3, 3) -=
          (1 / (0.005 * 0.005) - 1 / (0.02 * 0.02)) * x_in_from * x_in_from.transpose();
    }
    edges.push_back(e);
    InertialInterval iv;
    iv.from = k, iv.to = k + 1, iv.dt = dt;
    const int steps = 500;
    for (int i = 0; i < steps; ++i) {
      const double u = (i + 0.5) * dt / steps, t = k * dt + u, h = dt / steps;
      const Eigen::Matrix3d R = truth[size_t(k)].linear().transpose() * rotation(t);
      const Eigen::Vector3d f = rotation(t).transpose() * (acceleration(t) - g);
      iv.Rf += h * R * f, iv.uRf += h * u * R * f, iv.R += h * R, iv.uR += h * u * R;
    }
    intervals.push_back(iv);
  }
  edges.push_back({n - 1, 0, truth[size_t(n - 1)].inverse() * truth[0]});  // the spin's loop
  edges.back().information *= 25;
  auto worst_error = [&](const std::vector<Eigen::Isometry3d>& nodes) {
    double worst = 0;
    for (int k = 0; k < n; ++k)
      worst =
          std::max(worst, (nodes[size_t(k)].translation() - truth[size_t(k)].translation()).norm());
    return worst;
  };
  std::vector<Eigen::Isometry3d> held(n), solved;
  held[0] = truth[0];
  for (int k = 0; k + 1 < n; ++k)
    held[size_t(k + 1)] = held[size_t(k)] * edges[size_t(k)].from_T_to;
  // (the loop edge alone spreads the held error, see LoopEdgeSpreadsTheDriftAlongTheChain)
  EXPECT_GT(worst_error(held), 0.03);  // the slide the wall hid
  solved = held;
  optimise_pose_graph(solved, edges);
  const double edges_only = worst_error(solved);
  printf("worst position error: held %.4f m, edges %.4f m", worst_error(held), edges_only);
  solved = held;
  InertialCalibration calibration;
  optimise_pose_graph(solved, edges, 10, intervals, &calibration);
  printf(", with the accelerometer %.4f m\n", worst_error(solved));
  EXPECT_GT(edges_only, 0.015);  // the loop spreads the held slide; it cannot place it
  EXPECT_LT(worst_error(solved), 0.01);
  EXPECT_LT(worst_error(solved), edges_only / 4);
}

TEST(Evaluation, RigidOffsetHasNoTrajectoryError) {
  // Ground truth at 10 Hz turning and moving at constant rates; the estimate is stamped half-way
  // between samples (where interpolation is exact for this motion) and seen from another frame.
  auto truth = [](double k) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(k * 0.05, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(0.1 * k, -0.05 * k, 0.01 * k);
    return T;
  };
  Eigen::Isometry3d offset = Eigen::Isometry3d::Identity();
  offset.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  offset.translation() = Eigen::Vector3d(1, -2, 0.5);
  std::vector<Pose> gt, est;
  for (int k = 0; k < 50; ++k) gt.push_back({k * 0.1, truth(k)});
  for (int k = 0; k < 49; ++k) est.push_back({k * 0.1 + 0.05, offset * truth(k + 0.5)});
  TrajectoryError e = evaluate_trajectory(est, gt, 0.06);
  EXPECT_EQ(e.pairs, 49);
  EXPECT_LT(e.ate_rmse_m, 1e-9);
  EXPECT_LT(e.rpe_trans_m, 1e-9);
  EXPECT_LT(e.rpe_rot_deg, 1e-6);
  EXPECT_LT(e.final_yaw_error_deg, 1e-6);
  // One degree of extra yaw (about the world vertical) at the end shows as final yaw error.
  est[48].world_from_sensor =
      est[48].world_from_sensor *
      Eigen::Isometry3d(
          Eigen::AngleAxisd(1 * kDeg, truth(48.5).linear().transpose() * Eigen::Vector3d::UnitZ()));
  e = evaluate_trajectory(est, gt, 0.06);
  EXPECT_NEAR(e.final_yaw_error_deg, 1.0, 1e-6);
  EXPECT_EQ(evaluate_trajectory(est, gt, 0.02).pairs, 0);  // none within 20 ms
}

namespace {
// Redwood .log: per frame "k k k+1" then a 4x4 camera-to-world matrix.
std::vector<Eigen::Isometry3d> read_redwood_log(const std::string& path) {
  std::ifstream in(path);
  std::vector<Eigen::Isometry3d> out;
  int a, b, c;
  while (in >> a >> b >> c) {
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) in >> M(r, k);
    out.emplace_back(M);
  }
  return out;
}
}  // namespace

TEST(Tracking, RealFramesMatchTheirGroundTruth) {
  HIDA_REQUIRE_SHARED_DATA("icl_nuim_livingroom1");
  // ICL-NUIM living room 1, five frames with Kinect-like noise and a rendered ground truth.
  const std::string dir =
      std::string(HIDA_SHARED_DIR) + "/data/icl_nuim_livingroom1/open3d_testdata_5frames";
  const auto gt = read_redwood_log(dir + "/trajectory.log");
  ASSERT_EQ(gt.size(), 5u);
  auto source = sensor::open_source(dir);
  Tracker tracker;
  DepthFrame f;
  std::vector<ImuSample> imu;
  std::vector<Eigen::Isometry3d> est;
  while (source->read(f, imu, std::chrono::milliseconds(1000)) == sensor::ReadStatus::frame) {
    est.push_back(tracker.track(f, {}).world_from_sensor);
    EXPECT_FALSE(tracker.quality().lost);
  }
  ASSERT_EQ(est.size(), 5u);
  for (size_t k = 1; k < 5; ++k) {
    const auto e = relative_error(est[k - 1], est[k], gt[k - 1], gt[k]);
    EXPECT_LT(e.trans_m, 0.01) << k;
    EXPECT_LT(e.rot_deg, 0.5) << k;
  }
}
