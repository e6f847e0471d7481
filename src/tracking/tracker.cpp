// The tracking loop: prediction (gyro or constant velocity), ICP against the reference keyframe,
// keyframe selection and revisits (loop edges), loss and relocalisation, coverage.
#include <numbers>
#include <algorithm>
#include <cmath>
#include <limits>
#include <Eigen/Eigenvalues>

#include "hida/core/log.hpp"
#include "hida/tracking/tracking.hpp"
#include "icp.hpp"
#include "pose_graph.hpp"
#include "pyramid.hpp"
#include "voxel_map.hpp"

namespace hida::tracking {

settings::Section settings_section(Settings& s) {
  using settings::IntRange, settings::RealRange;
  return {"tracking",
          {{"pyramid_levels", s.pyramid_levels, IntRange{1, 6}},
           {"icp_iterations", s.icp_iterations, IntRange{1, 100}},
           {"max_depth_m", s.max_depth_m, RealRange{0.5, 20}},
           {"keyframe_translation_m", s.keyframe_translation_m, RealRange{0.001, 10}},
           {"keyframe_rotation_deg", s.keyframe_rotation_deg, RealRange{0.1, 180}},
           {"map_voxel_m", s.map_voxel_m, RealRange{0.005, 0.5}},
           {"loss_timeout_s", s.loss_timeout_s, RealRange{0.05, 10}}}};
}

int Coverage::count() const { return int(std::count(seen.begin(), seen.end(), true)); }

std::vector<int> Coverage::missing() const {
  std::vector<int> m;
  for (int s = 0; s < 12; ++s)
    if (!seen[size_t(s)]) m.push_back(s);
  return m;
}

namespace {

// Forgetting of the pivot fit per turning frame (~20 frames). The pivot is fixed in the camera
// frame, but a longer memory (0.99) measured worse on the simulated spins.
constexpr double kPivotMemory = 0.95;
constexpr double kBeltLever = 0.15;  // metres from the camera back to the body's turning axis
// With a gyro, rotation directions weaker than this share of the strongest keep the gyro's turn.
// At ICP's own degeneracy cut a view of a wall and a strip of floor turned a fraction of a degree
// a frame away from the gyro; 0.3 was chosen on the tuning spins (seeds 1-4, figures in the commit
// history) and is checked on held-out seeds by `hida bench track`.
constexpr double kGyroRotationRatio = 0.3;
// Largest disagreement between the gyro's and the tracked turn over a keyframe interval for its
// accelerometer term to be used (the gyro's bias turns it by 0.3 degrees in 1.5 s at most).
constexpr double kInertialMaxSlip = 0.75 * std::numbers::pi / 180;
constexpr double kBeltPrior =
    0.1;  // its weight: some fifty frames of a brisk turn's (I - R)^2 (0.02 to 0.5 measured)
// A relocalised pose is trusted when nearly all of what the frame and the map both see lies at
// the map's depth (a wrong pose shows as conflicts), over a little of the frame: a wearer who
// turned during a blackout may face a view the map barely covers (8 % on the seed-3 spin).
constexpr float kTrustedAgreeShare = 0.8f;
constexpr float kTrustedOverlapShare = 0.03f;
// A distinct map pose agreeing nearly as well as the best makes the answer ambiguous (a box
// room's walls look alike at 90 degrees): its share of agreeing points and their count against
// the best's.
constexpr float kRivalAgreeShare = 0.7f;
constexpr double kRivalAgreeRatio = 0.7;

double angle_of(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

Eigen::Matrix3d rotation_from_vector(const Eigen::Vector3d& w) {
  const double a = w.norm();
  return a > 0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

struct Keyframe {
  DepthFrame frame;  // as received: a few hundred kB, while its pyramid is ~10 MB
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  std::shared_ptr<const Pyramid> pyramid;  // null while evicted from the cache
  uint64_t last_used = 0;
};

struct FrameRecord {
  double timestamp = 0;
  int keyframe = -1;  // pose = keyframe pose * relative, or `relative` alone when -1
  Eigen::Isometry3d relative = Eigen::Isometry3d::Identity();
  bool lost = false;
};

}  // namespace

struct Tracker::Impl {
  explicit Impl(const Settings& c)
      : cfg(c), builder(c.min_depth_m, c.max_depth_m), map(c.map_voxel_m) {}

  Settings cfg;
  mutable PyramidBuilder builder;  // map() rebuilds pyramids of evicted keyframes
  std::vector<Keyframe> keyframes;
  std::vector<PoseGraphEdge> edges;
  int loop_edges = 0;
  mutable VoxelMap map;
  mutable bool map_stale = false;  // keyframe poses moved since the map was fused
  std::vector<FrameRecord> frames;
  int reference = -1;
  uint64_t clock = 0;

  // World and motion state.
  bool started = false, gravity = false, lost_mode = false;
  Eigen::Vector3d up = -Eigen::Vector3d::UnitY();  // world up (first camera frame: -y)
  Eigen::Vector3d heading0 = Eigen::Vector3d::UnitZ();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  int64_t first_time_ns = 0, last_time_ns = 0, last_good_ns = 0;
  int64_t last_map_search_ns = std::numeric_limits<int64_t>::min() / 2;
  // Motion model. A belt-worn camera turns about the wearer's body: the point `pivot` (camera
  // frame) stays put, so a turn R moves the camera by t = (I - R) pivot. The pivot is the least-
  // squares fit of the recent good frames (exponentially forgotten); what that leaves is walking,
  // a smoothed velocity. Depth-only ICP cannot see a slide along a bare wall and floor, and
  // there the model, not a noisy velocity, is what the prediction keeps.
  Eigen::Matrix3d pivot_A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d pivot_b = Eigen::Vector3d::Zero(), pivot{0, 0, -kBeltLever};
  Eigen::Vector3d velocity_t = Eigen::Vector3d::Zero();  // m/s beyond the turn, camera frame
  Eigen::Vector3d velocity_r = Eigen::Vector3d::Zero();  // rad/s, camera frame
  // Moment of the tracked turns, sum w w^T / |w| over the frames' world rotation vectors (its
  // trace: the angle turned): its principal axis is the wearer's vertical, which the first
  // camera's -y (the world's up without an IMU) misses by the belt camera's pitch.
  Eigen::Matrix3d turn_moment = Eigen::Matrix3d::Zero();
  bool gyro_seen = false, have_gyro_now = false;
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
  Eigen::Matrix3d open_gyro =
      Eigen::Matrix3d::Identity();  // the gyro's turn since the interval began

  Quality quality;
  Coverage coverage;

  // Pyramids carry one level more than ICP uses: 640x480 and up is tracked from half
  // resolution (its 2x2-averaged depth halves the range noise, and it is 4x cheaper), while the
  // full-resolution points go into the map.
  int pyramid_depth() const { return cfg.pyramid_levels + 1; }
  IcpOptions icp_options(const Pyramid& src) const {
    IcpOptions o;
    o.finest_level = !src.levels.empty() && src.levels[0].width >= 480 ? 1 : 0;
    o.coarsest_level = o.finest_level + cfg.pyramid_levels - 1;
    o.iterations = cfg.icp_iterations;
    return o;
  }
  // ICP against a target seen from `world_from_target`: a held translation follows the turn
  // about the body's pivot, and with gravity the height is held along the target's up.
  IcpOptions icp_options_at(const Pyramid& src, const Eigen::Isometry3d& world_from_target) const {
    IcpOptions o = icp_options(src);
    o.pivot = pivot;
    if (have_gyro_now) o.weak_ratio[0] = kGyroRotationRatio;
    if (gravity) o.vertical = world_from_target.linear().transpose() * up;
    return o;
  }

  // The map as a camera at `world_from_camera` with `frame`'s pinhole would see it.
  void render_view(const PyramidLevel& frame, const Eigen::Isometry3d& world_from_camera,
                   PyramidLevel& view) const {
    view.width = frame.width, view.height = frame.height;
    view.fx = frame.fx, view.fy = frame.fy, view.cx = frame.cx, view.cy = frame.cy;
    map.render(world_from_camera.inverse(), cfg.max_depth_m, view);
  }

  bool good(const IcpResult& r) const {
    return r.solved && r.inlier_share >= cfg.lost_inlier_share &&
           r.residual_m <= cfg.lost_residual_m;
  }

  // Shared, so that an eviction while it is in use cannot pull it away.
  std::shared_ptr<const Pyramid> pyramid_of(int k) {
    Keyframe& kf = keyframes[size_t(k)];
    kf.last_used = ++clock;
    if (!kf.pyramid)
      kf.pyramid = std::make_shared<const Pyramid>(builder.build(kf.frame, pyramid_depth()));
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
      if (cached <= cfg.max_cached_keyframes || oldest < 0) break;
      keyframes[size_t(oldest)].pyramid.reset();
    }
    return kf.pyramid;
  }

  // Rotation of the camera from the previous frame to `t_ns` (previous_from_current), from the
  // gyro: R <- R exp(omega dt) per sample interval, trapezoidal omega (the body-frame rate
  // integrates on the right). False when no sample arrived in this interval.
  bool integrate_gyro(std::span<const ImuSample> imu, int64_t t_ns, Eigen::Matrix3d& R) {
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

  // Adds the accelerometer samples of one frame interval to the open InertialInterval. Each
  // sample holds for the time since the one before (5 ms at 200 Hz); its rotation is
  // interpolated between the previous frame's and this one's. `gyro_turn`: the gyro's rotation
  // over the same frame interval (integrate_gyro), kept for the interval's slip check.
  void integrate_accel(std::span<const ImuSample> imu, const Eigen::Matrix3d& previous_rotation,
                       const Eigen::Matrix3d& gyro_turn, int64_t t_ns) {
    open_gyro = open_gyro * gyro_turn;
    if (!gravity || keyframes.empty()) open_valid = false;
    const Eigen::Quaterniond q0(previous_rotation), q1(pose.linear());
    const Eigen::Matrix3d from_world =
        keyframes.empty()
            ? Eigen::Matrix3d(Eigen::Matrix3d::Identity())
            : Eigen::Matrix3d(keyframes[size_t(open.from)].world_from_camera.linear().transpose());
    for (const ImuSample& s : imu) {
      if (!s.accel.allFinite() || s.timestamp_ns <= accel_time_ns) continue;
      const int64_t step_ns = s.timestamp_ns - accel_time_ns;
      accel_time_ns = s.timestamp_ns;
      if (step_ns > 20'000'000) open_valid = false;  // a gap (or the first sample): incomplete
      if (!open_valid || s.timestamp_ns <= open_start_ns) continue;
      const double alpha = std::clamp(
          1.0 - double(t_ns - s.timestamp_ns) / std::max(1.0, double(t_ns - last_time_ns)), 0.0,
          1.0);
      const Eigen::Matrix3d R = from_world * q0.slerp(alpha, q1).toRotationMatrix();
      const double h = double(step_ns) * 1e-9, u = double(s.timestamp_ns - open_start_ns) * 1e-9;
      const Eigen::Vector3d Rf = R * s.accel.cast<double>();
      open.Rf += h * Rf, open.uRf += h * u * Rf;
      open.R += h * R, open.uR += h * u * R;
    }
  }

  // World = the first camera's gravity-aligned frame: rows of its rotation are the first
  // heading (optical axis on the floor), up x heading (left) and up. The accelerometer's mean
  // over the samples of one frame interval (at rest or walking, the specific force is gravity
  // plus a little) gives up; as samples may start after the first frame, the first second of
  // frames may bring it, and everything tracked so far is turned into the new world.
  void adopt_gravity(std::span<const ImuSample> imu) {
    Eigen::Vector3d accel = Eigen::Vector3d::Zero();
    int n = 0;
    for (const ImuSample& s : imu)
      if (s.accel.allFinite()) accel += s.accel.cast<double>(), ++n;
    if (n == 0) return;
    accel /= n;
    if (accel.norm() < 7 || accel.norm() > 12.5) return;  // far from rest: no clean gravity
    const Eigen::Vector3d up_w = pose.linear() * accel.normalized();
    Eigen::Vector3d fwd = heading0 - heading0.dot(up_w) * up_w;  // first optical axis
    if (fwd.norm() < 0.1) return;                                // looking straight up or down
    fwd.normalize();
    Eigen::Isometry3d G = Eigen::Isometry3d::Identity();  // about the first camera centre
    G.linear().row(0) = fwd.transpose();
    G.linear().row(1) = up_w.cross(fwd).transpose();
    G.linear().row(2) = up_w.transpose();
    for (Keyframe& kf : keyframes) kf.world_from_camera = G * kf.world_from_camera;
    for (FrameRecord& f : frames)
      if (f.keyframe < 0) f.relative = G * f.relative;
    pose = G * pose;
    // Re-fused now, while there are a keyframe or two: left stale, the whole map was fused again
    // when the scan ended, while the wearer waits for the result.
    map_stale = map_stale || !keyframes.empty();
    refresh_map();
    gravity = true;
    up = Eigen::Vector3d::UnitZ();
    heading0 = Eigen::Vector3d::UnitX();
    fit_pivot(pose);  // the prior's axis is vertical now
  }

  void update_coverage(bool tracked) {
    Eigen::Vector3d f = pose.linear().col(2);
    f -= f.dot(up) * up;
    if (f.norm() < 1e-3) return;
    const double ccw = std::atan2(up.dot(heading0.cross(f)), heading0.dot(f));
    const double clockwise_deg = -ccw / kDeg;
    const int sector = ((int(std::floor((clockwise_deg + 15) / 30)) % 12) + 12) % 12;
    coverage.current = sector;
    if (tracked) coverage.seen[size_t(sector)] = true;
  }

  // `information`: of the pose relative to the reference keyframe (see PoseGraphEdge).
  void add_keyframe(const DepthFrame& frame, Pyramid&& pyr,
                    const Eigen::Isometry3d& world_from_camera,
                    const Matrix6d& information = measurement_information_blind()) {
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
    const int newest = int(keyframes.size()) - 1;
    if (newest > 0 && open_valid) {
      // The gyro's turn over the interval must match the tracked one: where ICP slipped (a view
      // of one plane), the rotations the integrals used are off, and so would the term be.
      const Eigen::Matrix3d tracked_turn =
          keyframes[size_t(open.from)].world_from_camera.linear().transpose() *
          world_from_camera.linear();
      if (angle_of(open_gyro.transpose() * tracked_turn) < kInertialMaxSlip) {
        open.to = newest;
        open.dt = double(frame.timestamp_ns - open_start_ns) * 1e-9;
        intervals.push_back(open);
      }
    }
    open = {};
    open_gyro.setIdentity();
    open.from = newest;
    open_start_ns = frame.timestamp_ns;
    open_valid = gravity;
    reference = newest;
    pyramid_of(reference);  // stamps it and applies the cache budget
  }

  bool connected(int a, int b) const {
    for (const PoseGraphEdge& e : edges)
      if ((e.from == a && e.to == b) || (e.from == b && e.to == a)) return true;
    return false;
  }

  // Keyframe seeing most like `world_from_camera`: the smallest angle between the optical
  // axes, a metre of offset counting like 30 degrees. -1 if none within the limits.
  int nearest_keyframe(const Eigen::Isometry3d& world_from_camera, int exclude, double max_angle,
                       double max_dist) const {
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

  void optimise() {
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

  // After a good frame: a new keyframe when it has moved or overlaps too little -- unless a
  // stored keyframe (not the reference) sees the same, which then becomes the reference; when
  // it is not the reference's neighbour that closes a loop.
  void manage_keyframes(const DepthFrame& frame, Pyramid& src, const IcpResult& r) {
    const Eigen::Isometry3d& rel = r.target_from_source;
    if (rel.translation().norm() < cfg.keyframe_translation_m &&
        angle_of(rel.linear()) < cfg.keyframe_rotation_deg * kDeg &&
        r.inlier_share >= cfg.keyframe_min_inlier_share)
      return;
    const int other = nearest_keyframe(pose, reference, cfg.keyframe_rotation_deg * kDeg,
                                       cfg.keyframe_translation_m);
    if (other >= 0) {
      const Keyframe& kf = keyframes[size_t(other)];
      const IcpResult r2 =
          align(src, *pyramid_of(other), kf.world_from_camera.inverse() * pose, icp_options(src));
      if (good(r2) &&
          r2.inlier_share >= std::max(r.inlier_share, float(cfg.keyframe_min_inlier_share))) {
        if (!connected(reference, other)) {
          // Two measurements chained: roughly twice the uncertainty of the first.
          edges.push_back({reference, other, rel * r2.target_from_source.inverse(),
                           0.5 * measurement_information(r)});
          if (std::abs(other - reference) > 1) {
            ++loop_edges;
            log::info("tracking: loop closed between keyframes %d and %d", reference, other);
            optimise();
          }
        }
        reference = other;
        pose = keyframes[size_t(other)].world_from_camera * r2.target_from_source;
        return;
      }
    }
    add_keyframe(frame, std::move(src), pose, measurement_information(r));
  }

  // A jump beyond walking speed, or a turn the gyro did not feel, is a wrong minimum (a slide
  // along a bare wall), not motion. `elapsed_s`: since the last good frame. Without a gyro a
  // tracked frame may turn away from the constant-velocity guess by what a body turns in
  // `elapsed_s` (120 deg/s, a brisk turn), a relocalised one by any yaw the hypotheses cover;
  // either may move only by what a wearer on the spot sways and shuffles, beyond the turn's own
  // swing about the pivot.
  bool plausible(const Eigen::Isometry3d& measured, const Eigen::Isometry3d& predicted,
                 double elapsed_s, bool relocalising = false) const {
    Eigen::Isometry3d c = predicted.inverse() * measured;
    c.translation() -=
        (Eigen::Matrix3d::Identity() - c.linear()) * pivot;  // beyond a turn on the spot
    const double max_turn_deg = have_gyro_now  ? 1.5 + 2.0 * elapsed_s
                                : relocalising ? 360
                                               : 5 + 120 * elapsed_s;
    const double max_move_m = have_gyro_now  ? 0.015 + 0.25 * elapsed_s
                              : relocalising ? 0.05 + 0.1 * elapsed_s
                                             : 0.10 + 0.3 * elapsed_s;
    return c.translation().norm() < max_move_m && angle_of(c.linear()) < max_turn_deg * kDeg;
  }

  // The body's vertical (world frame): gravity's where known, else the axis of the turns
  // tracked so far once they add up to 45 degrees, else the first camera's up.
  Eigen::Vector3d body_axis() const {
    if (gravity || turn_moment.trace() < 45 * kDeg) return up;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(turn_moment);
    const Eigen::Vector3d a = es.eigenvectors().col(2);
    return a.dot(up) < 0 ? -a : a;
  }

  // Enough of the frame seen by the map too, and nearly all of it at the map's depth.
  static bool trusted(const ViewAgreement& a) {
    return a.agree_share() >= kTrustedAgreeShare && a.overlap_share() >= kTrustedOverlapShare;
  }

  // The free-space check of a relocalisation: the frame against the map rendered from its pose,
  // one level above the finest ICP level.
  bool agrees_with_map(const Pyramid& src, const Eigen::Isometry3d& pose) {
    const IcpOptions o = icp_options(src);
    const int level = std::min(o.finest_level + 1, int(src.levels.size()) - 1);
    if (level < 0 || map_points() == 0) return false;
    PyramidLevel view;
    render_view(src.levels[size_t(level)], pose, view);
    const ViewAgreement a =
        agreement(src.levels[size_t(level)], view, pose.linear().transpose() * body_axis());
    log::debug(
        "tracking: relocalisation check: %d of %d points agree with the map (%.0f %% of the frame)",
        a.agree, a.overlap, 100.0 * a.overlap_share());
    return trusted(a);
  }

  // `world_from_camera` turned by `yaw` about the body's vertical axis through the pivot.
  Eigen::Isometry3d turned(const Eigen::Isometry3d& world_from_camera, double yaw) const {
    Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
    turn.linear() = Eigen::AngleAxisd(yaw, world_from_camera.linear().transpose() * body_axis())
                        .toRotationMatrix();
    turn.translation() = (Eigen::Matrix3d::Identity() - turn.linear()) * pivot;
    return world_from_camera * turn;
  }

  // The frame against the stored keyframes, from where the wearer stands: the predicted pose
  // turned about the vertical by 0, +-15, +-30, ... degrees, each tried coarsely against the
  // keyframe looking most that way; the best few are refined over the whole pyramid.
  bool relocalise(const Pyramid& src, const Eigen::Isometry3d& predicted, int64_t t_ns,
                  IcpResult& out) {
    struct Hypothesis {
      int keyframe;
      IcpResult coarse;
    };
    std::vector<Hypothesis> hyps;
    IcpOptions coarse = icp_options(src);
    coarse.finest_level = coarse.coarsest_level;
    coarse.iterations = 8;
    const int steps = int(cfg.relocalise_yaw_range_deg / 15);
    for (int s = 0; s <= 2 * steps; ++s) {
      const double yaw = (s % 2 ? 1 : -1) * ((s + 1) / 2) * 15 * kDeg;  // 0, +15, -15, +30, ...
      const Eigen::Isometry3d guess = turned(predicted, yaw);
      const int k = nearest_keyframe(guess, -1, 40 * kDeg, 1.0);
      if (k < 0) continue;
      const IcpResult r = align(src, *pyramid_of(k),
                                keyframes[size_t(k)].world_from_camera.inverse() * guess, coarse);
      if (r.solved) hyps.push_back({k, r});
    }
    std::sort(hyps.begin(), hyps.end(), [](const Hypothesis& a, const Hypothesis& b) {
      return a.coarse.inlier_share > b.coarse.inlier_share;
    });
    bool found = false;
    for (size_t i = 0; i < std::min<size_t>(3, hyps.size()); ++i) {
      const IcpResult r = align(src, *pyramid_of(hyps[i].keyframe),
                                hyps[i].coarse.target_from_source, icp_options(src));
      if (!good(r) || r.inlier_share < cfg.relocalise_inlier_share) continue;
      const Eigen::Isometry3d pose =
          keyframes[size_t(hyps[i].keyframe)].world_from_camera * r.target_from_source;
      if (!plausible(pose, predicted, double(t_ns - last_good_ns) * 1e-9, true) ||
          !agrees_with_map(src, pose))
        continue;
      if (found && r.inlier_share <= out.inlier_share) continue;
      out = r;
      reference = hyps[i].keyframe;
      found = true;
    }
    // The map search costs some 0.2 s of a core (measured at 640x480): at most five a second.
    if (found || t_ns - last_map_search_ns < 200'000'000) return found;
    last_map_search_ns = t_ns;
    return relocalise_in_map(src, predicted, t_ns, out);
  }

  // When no keyframe looks the way the wearer may have turned (a blackout without a gyro, and
  // any yaw since): the frame against the fused map, from where the wearer stands. For yaw
  // hypotheses every 15 degrees about the body's axis through the pivot, the map is rendered
  // from the hypothesis at the coarsest ICP level and the frame aligned to that view; each
  // result is rendered again and scored by how the frame agrees with the map where both see
  // something (ViewAgreement). The best, unless a distinct pose agrees nearly as well (a box
  // room's walls look alike at 90 degrees), is refined against the keyframe looking most that
  // way and trusted when it passes the same check one level finer. `held`: the pose the loss
  // left. Measured on the 10 Hz seed-3 spin blacked out for 1 s from 6 s: the wearer turned 47
  // degrees into a view that shares 8 % with the map, relocalised on the first frame with depth,
  // 1 mm and 0.07 degrees off.
  bool relocalise_in_map(const Pyramid& src, const Eigen::Isometry3d& held, int64_t t_ns,
                         IcpResult& out) {
    const IcpOptions full = icp_options(src);
    const int coarsest = std::min(full.coarsest_level, int(src.levels.size()) - 1);
    if (coarsest < full.finest_level || map_points() == 0) return false;
    Pyramid view;  // the map rendered at the coarsest ICP level (the finer ones stay empty)
    view.levels.resize(size_t(coarsest) + 1);
    const PyramidLevel& coarse = src.levels[size_t(coarsest)];
    PyramidLevel& coarse_view = view.levels[size_t(coarsest)];
    auto options = [&](const Eigen::Isometry3d& guess, int finest, int coarsest_level) {
      IcpOptions o = icp_options_at(src, guess);
      o.finest_level = finest, o.coarsest_level = coarsest_level;
      o.weak_ratio = {
          0.001, 0.001};  // a strip of wall holds the pose weakly, but the guess is 15 degrees off
      return o;
    };
    struct Candidate {
      Eigen::Isometry3d pose;
      ViewAgreement agreement;
    };
    std::vector<Candidate> candidates;
    const Eigen::Vector3d vertical = body_axis();
    const Eigen::Vector3d axis = held.linear().transpose() * vertical;  // camera frame
    for (int step = 0; step < 24; ++step) {
      const Eigen::Isometry3d guess = turned(held, step * 15 * kDeg);
      render_view(coarse, guess, coarse_view);
      const IcpResult r =
          align(src, view, Eigen::Isometry3d::Identity(), options(guess, coarsest, coarsest));
      if (!r.solved) continue;
      const Eigen::Isometry3d pose = rigid(guess * r.target_from_source);
      // A belt camera stays upright: what tilted away from the body's axis has rolled into a
      // wrong minimum (a room's walls look alike upside down).
      const double tilt =
          std::acos(std::clamp(axis.dot(pose.linear().transpose() * vertical), -1.0, 1.0));
      if (tilt > 10 * kDeg) continue;
      render_view(coarse, pose, coarse_view);
      candidates.push_back({pose, agreement(coarse, coarse_view, axis)});
    }
    const Candidate* best = nullptr;
    for (const Candidate& c : candidates)
      if (trusted(c.agreement) && (!best || c.agreement.agree > best->agreement.agree)) best = &c;
    if (!best) return false;
    for (const Candidate& c : candidates) {
      const Eigen::Isometry3d d = best->pose.inverse() * c.pose;
      const bool distinct = angle_of(d.linear()) > 10 * kDeg || d.translation().norm() > 0.1;
      if (distinct && c.agreement.agree_share() >= kRivalAgreeShare &&
          c.agreement.agree >= kRivalAgreeRatio * best->agreement.agree) {
        log::info("tracking: relocalisation in the map is ambiguous (%d vs %d agreeing points)",
                  c.agreement.agree, best->agreement.agree);
        return false;
      }
    }
    // The yaw found, the pose comes from the keyframe looking most that way, at full ICP
    // resolution: the 2 cm map alone left it a degree off.
    const int k =
        nearest_keyframe(best->pose, -1, std::numbers::pi, std::numeric_limits<double>::infinity());
    const Eigen::Isometry3d& kf = keyframes[size_t(k)].world_from_camera;
    const IcpResult r = align(src, *pyramid_of(k), kf.inverse() * best->pose,
                              options(best->pose, full.finest_level, coarsest));
    if (!r.solved) return false;
    const Eigen::Isometry3d pose = kf * r.target_from_source;
    if (!plausible(pose, held, double(t_ns - last_good_ns) * 1e-9, true) ||
        !agrees_with_map(src, pose))
      return false;
    log::info("tracking: relocalised in the map at t = %.3f s, %.1f degrees from where it was lost",
              double(t_ns) * 1e-9, angle_of(held.linear().transpose() * pose.linear()) / kDeg);
    out = r;
    reference = k;
    return true;
  }

  // Least squares over the recent turns (I - R_k) pivot = t_k, plus a prior that holds while
  // few turns have been seen and where sway beats them: a belt sits in front of the body, its
  // vertical turning axis kBeltLever behind the camera (anthropometry: half a waist's depth).
  // Only the horizontal part is held; the fit alone places the pivot along the vertical, which
  // a pure turn cannot see (regularised towards the camera centre there). Held at the camera's
  // height with the prior's weight, the spins' ATE moved by millimetres either way, and the
  // gyro's prediction across the 1 s blackout ended 4.5 cm off instead of 1.7 cm; an inverted
  // pendulum about the ankles (the pivot 0.25 to 1 m below) measured worse on the spins.
  void fit_pivot(const Eigen::Isometry3d& world_from_camera) {
    const Eigen::Vector3d a = world_from_camera.linear().transpose() * up;  // camera frame
    Eigen::Vector3d forward = Eigen::Vector3d::UnitZ() - a.z() * a;
    if (forward.norm() < 0.1) forward = Eigen::Vector3d::UnitZ();  // looking straight down
    const Eigen::Vector3d prior = -kBeltLever * forward.normalized();
    const Eigen::Matrix3d W = kBeltPrior * (Eigen::Matrix3d::Identity() - a * a.transpose());
    pivot = (pivot_A + W + 1e-5 * Eigen::Matrix3d::Identity()).ldlt().solve(pivot_b + W * prior);
    if (!pivot.allFinite() || pivot.norm() > 2.0) pivot = prior;
  }

  // The gyro's rotation when it has one, else constant angular velocity; the turn's
  // translation (I - R) pivot, plus the smoothed walking velocity when `walking`. ICP starts
  // from the walking prediction but holds directions the geometry leaves free at the standing
  // one: a velocity kept there would be measured back by the next frame and slide on for ever.
  Eigen::Isometry3d predict(double dt, bool have_gyro, const Eigen::Matrix3d& gyro_R,
                            bool walking) const {
    Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
    delta.linear() = have_gyro ? gyro_R : rotation_from_vector(velocity_r * dt);
    delta.translation() = (Eigen::Matrix3d::Identity() - delta.linear()) * pivot;
    if (walking) delta.translation() += velocity_t * dt;
    return pose * delta;
  }

  Pose track(const DepthFrame& frame, std::span<const ImuSample> imu) {
    const int64_t t_ns = frame.timestamp_ns;
    const Eigen::Matrix3d previous_rotation = pose.linear();
    const double dt = started ? std::clamp(double(t_ns - last_time_ns) * 1e-9, 0.0, 1.0) : 0.0;
    Eigen::Matrix3d gyro_R;
    const bool have_gyro = integrate_gyro(imu, t_ns, gyro_R);
    have_gyro_now = have_gyro;
    if (!started) gyro_time_ns = std::max(gyro_time_ns, t_ns);
    Pyramid src = builder.build(frame, pyramid_depth());
    const bool usable = src.valid_points >= 500;

    IcpResult r;
    bool ok = false;
    if (!started) {
      started = true;
      first_time_ns = t_ns;
    } else {
      const Eigen::Isometry3d predicted = predict(dt, have_gyro, gyro_R, true);
      if (usable && reference >= 0 && !lost_mode) {
        const Keyframe& kf = keyframes[size_t(reference)];
        const Eigen::Isometry3d standing = predict(dt, have_gyro, gyro_R, false);
        r = align(src, *pyramid_of(reference), kf.world_from_camera.inverse() * predicted,
                  kf.world_from_camera.inverse() * standing,
                  icp_options_at(src, kf.world_from_camera));
        const Eigen::Isometry3d measured = kf.world_from_camera * r.target_from_source;
        ok = good(r) && plausible(measured, predicted, dt);
      }
      bool relocalised = false;
      if (usable && reference >= 0 && !ok) ok = relocalised = relocalise(src, predicted, t_ns, r);
      if (ok) {
        const Eigen::Isometry3d measured =
            keyframes[size_t(reference)].world_from_camera * r.target_from_source;
        if (!relocalised && dt > 0) {
          const Eigen::Isometry3d delta = pose.inverse() * measured;
          const Eigen::AngleAxisd aa(delta.linear());
          const Eigen::Matrix3d M = Eigen::Matrix3d::Identity() - delta.linear();
          if (aa.angle() > 0.2 * kDeg) {
            pivot_A = kPivotMemory * pivot_A + M.transpose() * M;
            pivot_b = kPivotMemory * pivot_b + M.transpose() * delta.translation();
            fit_pivot(measured);
          }
          velocity_t = 0.5 * velocity_t + 0.5 * (delta.translation() - M * pivot) / dt;
          velocity_r = aa.angle() * aa.axis() / dt;
          const Eigen::Vector3d w = pose.linear() * (aa.angle() * aa.axis());
          if (w.norm() > 0) turn_moment += w * w.transpose() / w.norm();
        } else {
          velocity_t.setZero(), velocity_r.setZero();
        }
        pose = rigid(measured);
      } else {
        pose = rigid(predicted);  // held from now on, or turned by the gyro
        velocity_t.setZero(), velocity_r.setZero();
      }
    }

    integrate_accel(imu, previous_rotation, gyro_R, t_ns);
    if (!gravity && t_ns - first_time_ns < 1'000'000'000) adopt_gravity(imu);
    if (reference < 0 && usable) {  // the first frame with depth founds the map
      add_keyframe(frame, std::move(src), pose);
      quality = {1.f, 0.f, 1.f, false};
      lost_mode = false;
    } else if (ok) {
      quality = {r.inlier_share, r.residual_m, r.degeneracy, false};
      manage_keyframes(frame, src, r);
      lost_mode = false;
    } else {
      quality = {r.inlier_share, r.residual_m, r.degeneracy, true};
      if (!lost_mode) log::info("tracking: lost at t = %.3f s", double(t_ns) * 1e-9);
      lost_mode = true;
      // Turned on into a part of the room no keyframe has seen, nothing can relocalise the
      // frame. With a gyro the predicted pose is still good (rotation from the gyro, the turn's
      // translation from the pivot model): after the loss timeout, anchor a new keyframe there,
      // linked to the last one by the prediction, and let the loop closure at the end of the
      // spin absorb the error.
      if (usable && have_gyro && reference >= 0 &&
          double(t_ns - last_good_ns) * 1e-9 >= cfg.loss_timeout_s) {
        log::info("tracking: new keyframe from the gyro's prediction at t = %.3f s",
                  double(t_ns) * 1e-9);
        add_keyframe(frame, std::move(src), pose);
        lost_mode = false;
        last_good_ns = t_ns;
      }
    }
    if (!quality.lost) last_good_ns = t_ns;  // (also set when a keyframe is anchored above)
    update_coverage(!quality.lost);
    log::debug(
        "tracking: t %.3f  inliers %.2f  residual %.4f m  degeneracy %.2e  %s  keyframe %d/%zu",
        double(t_ns) * 1e-9, double(quality.inlier_share), double(quality.residual_m),
        double(quality.degeneracy), quality.lost ? "LOST" : "ok", reference, keyframes.size());

    FrameRecord rec;
    rec.timestamp = double(t_ns) * 1e-9;
    rec.keyframe = reference;
    rec.relative =
        reference >= 0 ? keyframes[size_t(reference)].world_from_camera.inverse() * pose : pose;
    rec.lost = quality.lost;
    frames.push_back(rec);
    last_time_ns = t_ns;
    return {rec.timestamp, pose};
  }

  void close_loop() {
    const int last = int(keyframes.size()) - 1;
    if (loop_edges == 0 && last >= 3) {
      // The last keyframe against the first ones, from the tracked estimate.
      for (int j = 0; j <= std::min(2, last - 2); ++j) {
        const Eigen::Isometry3d guess = keyframes[size_t(j)].world_from_camera.inverse() *
                                        keyframes[size_t(last)].world_from_camera;
        if (angle_of(guess.linear()) > 2 * cfg.keyframe_rotation_deg * kDeg) continue;
        const auto first = pyramid_of(j), latest = pyramid_of(last);
        const IcpResult r = align(*latest, *first, guess, icp_options(*latest));
        if (!good(r) || r.inlier_share < cfg.relocalise_inlier_share) continue;
        edges.push_back({j, last, r.target_from_source, measurement_information(r)});
        ++loop_edges;
        break;
      }
    }
    if (loop_edges > 0) {
      optimise();
      if (reference >= 0)
        pose = keyframes[size_t(reference)].world_from_camera * frames.back().relative;
    }
  }

  size_t map_points() const {
    refresh_map();
    return map.size();
  }

  PointCloud fused_map() const {
    refresh_map();
    return map.cloud();
  }

  void refresh_map() const {
    if (map_stale) {
      map.clear();
      for (const Keyframe& kf : keyframes) {
        if (kf.pyramid) map.integrate(*kf.pyramid, kf.world_from_camera);
        else map.integrate(builder.build(kf.frame, 2), kf.world_from_camera);
      }
      map_stale = false;
    }
  }
};

Tracker::Tracker(const Settings& config) : impl_(std::make_unique<Impl>(config)) {}
Tracker::~Tracker() = default;
Pose Tracker::track(const DepthFrame& frame, std::span<const ImuSample> imu) {
  return impl_->track(frame, imu);
}
Quality Tracker::quality() const { return impl_->quality; }
Coverage Tracker::coverage() const { return impl_->coverage; }
void Tracker::close_loop() { impl_->close_loop(); }
PointCloud Tracker::map() const { return impl_->fused_map(); }
bool Tracker::gravity_aligned() const { return impl_->gravity; }
int Tracker::keyframe_count() const { return int(impl_->keyframes.size()); }
int Tracker::loop_closures() const { return impl_->loop_edges; }

std::vector<Pose> Tracker::trajectory() const {
  std::vector<Pose> out;
  out.reserve(impl_->frames.size());
  for (const FrameRecord& f : impl_->frames)
    out.push_back(
        {f.timestamp, f.keyframe >= 0
                          ? impl_->keyframes[size_t(f.keyframe)].world_from_camera * f.relative
                          : f.relative});
  return out;
}

size_t Tracker::memory_bytes() const {
  size_t b = impl_->map.memory_bytes() + impl_->frames.capacity() * sizeof(FrameRecord) +
             impl_->edges.capacity() * sizeof(PoseGraphEdge) +
             impl_->intervals.capacity() * sizeof(InertialInterval);
  for (const Keyframe& kf : impl_->keyframes) {
    b += kf.frame.depth.capacity() * 2 + kf.frame.rgb.capacity();
    if (kf.pyramid) b += kf.pyramid->memory_bytes();
  }
  return b;
}

}  // namespace hida::tracking
