// The tracking loop: prediction (gyro or constant velocity), ICP against the reference keyframe,
// keyframe selection and revisits (loop edges), loss, coverage; relocalisation is in
// relocalise.cpp. Its parts: the motion model (motion_model.hpp), the IMU's integrals
// (inertial.hpp) and the keyframes with their pose graph and map (keyframe_graph.hpp).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>

#include "hida/core/log.hpp"
#include "hida/tracking/tracking.hpp"
#include "tracker_impl.hpp"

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

// With a gyro, rotation directions weaker than this share of the strongest keep the gyro's turn.
// At ICP's own degeneracy cut a view of a wall and a strip of floor turned away from the gyro,
// a fraction of a degree a frame; the value was chosen on the tuning spins and is checked on
// held-out seeds by `hida bench track`.
constexpr double kGyroRotationRatio = 0.3;

}  // namespace

IcpOptions Tracker::Impl::icp_options(const Pyramid& src) const {
  IcpOptions o;
  o.finest_level = !src.levels.empty() && src.levels[0].width >= 480 ? 1 : 0;
  o.coarsest_level = o.finest_level + cfg.pyramid_levels - 1;
  o.iterations = cfg.icp_iterations;
  return o;
}

// ICP against a target seen from `world_from_target`: a held translation follows the turn
// about the body's pivot, and with gravity the height is held along the target's up.
IcpOptions Tracker::Impl::icp_options_at(const Pyramid& src,
                                         const Eigen::Isometry3d& world_from_target) const {
  IcpOptions o = icp_options(src);
  o.pivot = motion.pivot;
  if (have_gyro_now) o.weak_ratio[0] = kGyroRotationRatio;
  if (gravity) o.vertical = world_from_target.linear().transpose() * up;
  return o;
}

bool Tracker::Impl::good(const IcpResult& r) const {
  return r.solved && r.inlier_share >= cfg.lost_inlier_share && r.residual_m <= cfg.lost_residual_m;
}

// As samples may start after the first frame, the first second of frames may bring gravity
// (inertial.hpp's gravity_frame), and everything tracked so far is turned into the new world.
void Tracker::Impl::adopt_gravity(std::span<const ImuSample> imu) {
  const std::optional<Eigen::Isometry3d> G = gravity_frame(imu, pose, heading0);
  if (!G) return;
  graph.move_world(*G);
  for (FrameRecord& f : frames)
    if (f.keyframe < 0) f.relative = *G * f.relative;
  pose = *G * pose;
  gravity = true;
  up = Eigen::Vector3d::UnitZ();
  heading0 = Eigen::Vector3d::UnitX();
  motion.fit_pivot(pose, up);  // the prior's axis is vertical now
}

void Tracker::Impl::update_coverage(bool tracked) {
  Eigen::Vector3d f = pose.linear().col(2);
  f -= f.dot(up) * up;
  if (f.norm() < 1e-3) return;
  const double ccw = std::atan2(up.dot(heading0.cross(f)), heading0.dot(f));
  const double clockwise_deg = -ccw / kDeg;
  const int sector = ((int(std::floor((clockwise_deg + 15) / 30)) % 12) + 12) % 12;
  coverage.current = sector;
  if (tracked) coverage.seen[size_t(sector)] = true;
}

// `information`: of the pose relative to the reference keyframe (see PoseGraphEdge). The new
// keyframe also ends the accelerometer's open interval.
void Tracker::Impl::add_keyframe(const DepthFrame& frame, Pyramid&& pyr,
                                 const Eigen::Isometry3d& world_from_camera,
                                 const Matrix6d& information) {
  graph.add_keyframe(frame, std::move(pyr), world_from_camera, information);
  inertial.close_interval(graph.reference, frame.timestamp_ns,
                          graph.keyframes[size_t(inertial.open.from)].world_from_camera,
                          world_from_camera, gravity);
}

// After a good frame: a new keyframe when it has moved or overlaps too little -- unless a
// stored keyframe (not the reference) sees the same, which then becomes the reference; when
// it is not the reference's neighbour that closes a loop.
void Tracker::Impl::manage_keyframes(const DepthFrame& frame, Pyramid& src, const IcpResult& r) {
  const Eigen::Isometry3d& rel = r.target_from_source;
  if (rel.translation().norm() < cfg.keyframe_translation_m &&
      angle_of(rel.linear()) < cfg.keyframe_rotation_deg * kDeg &&
      r.inlier_share >= cfg.keyframe_min_inlier_share)
    return;
  int& reference = graph.reference;
  const int other = graph.nearest_keyframe(pose, reference, cfg.keyframe_rotation_deg * kDeg,
                                           cfg.keyframe_translation_m);
  if (other >= 0) {
    const Keyframe& kf = graph.keyframes[size_t(other)];
    const IcpResult r2 = align(src, *graph.pyramid_of(other), kf.world_from_camera.inverse() * pose,
                               icp_options(src));
    if (good(r2) &&
        r2.inlier_share >= std::max(r.inlier_share, float(cfg.keyframe_min_inlier_share))) {
      if (!graph.connected(reference, other)) {
        // Two measurements chained: roughly twice the uncertainty of the first.
        graph.edges.push_back({reference, other, rel * r2.target_from_source.inverse(),
                               0.5 * measurement_information(r)});
        if (std::abs(other - reference) > 1) {
          ++graph.loop_edges;
          log::info("tracking: loop closed between keyframes %d and %d", reference, other);
          graph.optimise(inertial.intervals, gravity);
        }
      }
      reference = other;
      pose = graph.keyframes[size_t(other)].world_from_camera * r2.target_from_source;
      return;
    }
  }
  add_keyframe(frame, std::move(src), pose, measurement_information(r));
}

Pose Tracker::Impl::track(const DepthFrame& frame, std::span<const ImuSample> imu) {
  const int64_t t_ns = frame.timestamp_ns;
  const Eigen::Matrix3d previous_rotation = pose.linear();
  const double dt = started ? std::clamp(double(t_ns - last_time_ns) * 1e-9, 0.0, 1.0) : 0.0;
  Eigen::Matrix3d gyro_R;
  const bool have_gyro = inertial.integrate_gyro(imu, t_ns, gyro_R);
  have_gyro_now = have_gyro;
  if (!started) inertial.gyro_time_ns = std::max(inertial.gyro_time_ns, t_ns);
  Pyramid src = graph.build(frame);
  const bool usable = src.valid_points >= 500;
  const int& reference = graph.reference;

  IcpResult r;
  bool ok = false;
  if (!started) {
    started = true;
    first_time_ns = t_ns;
  } else {
    const Eigen::Isometry3d predicted = motion.predict(pose, dt, have_gyro, gyro_R);
    if (usable && reference >= 0 && !lost_mode) {
      const Keyframe& kf = graph.keyframes[size_t(reference)];
      const Eigen::Isometry3d held = motion.anchor(pose, dt, have_gyro, gyro_R, up);
      r = align(src, *graph.pyramid_of(reference), kf.world_from_camera.inverse() * predicted,
                kf.world_from_camera.inverse() * held, icp_options_at(src, kf.world_from_camera));
      const Eigen::Isometry3d measured = kf.world_from_camera * r.target_from_source;
      ok = good(r) && motion.plausible(measured, predicted, dt, have_gyro_now);
    }
    bool relocalised = false;
    if (usable && reference >= 0 && !ok) ok = relocalised = relocalise(src, predicted, t_ns, r);
    if (ok) {
      const Eigen::Isometry3d measured =
          graph.keyframes[size_t(reference)].world_from_camera * r.target_from_source;
      if (!relocalised && dt > 0) motion.update(pose, measured, dt, up);
      else motion.stop();
      pose = rigid(measured);
    } else {
      pose = rigid(predicted);  // held from now on, or turned by the gyro
      motion.stop();
    }
  }

  const Eigen::Isometry3d* open_keyframe =
      graph.keyframes.empty() ? nullptr
                              : &graph.keyframes[size_t(inertial.open.from)].world_from_camera;
  inertial.integrate_accel(imu, previous_rotation, pose, gyro_R, last_time_ns, t_ns, open_keyframe,
                           gravity);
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
      double(quality.degeneracy), quality.lost ? "LOST" : "ok", reference, graph.keyframes.size());

  FrameRecord rec;
  rec.timestamp = double(t_ns) * 1e-9;
  rec.keyframe = reference;
  rec.relative =
      reference >= 0 ? graph.keyframes[size_t(reference)].world_from_camera.inverse() * pose : pose;
  rec.lost = quality.lost;
  frames.push_back(rec);
  last_time_ns = t_ns;
  return {rec.timestamp, pose};
}

void Tracker::Impl::close_loop() {
  const std::vector<Keyframe>& keyframes = graph.keyframes;
  const int last = int(keyframes.size()) - 1;
  if (graph.loop_edges == 0 && last >= 3) {
    // The last keyframe against the first ones, from the tracked estimate.
    for (int j = 0; j <= std::min(2, last - 2); ++j) {
      const Eigen::Isometry3d guess = keyframes[size_t(j)].world_from_camera.inverse() *
                                      keyframes[size_t(last)].world_from_camera;
      if (angle_of(guess.linear()) > 2 * cfg.keyframe_rotation_deg * kDeg) continue;
      const auto first = graph.pyramid_of(j), latest = graph.pyramid_of(last);
      const IcpResult r = align(*latest, *first, guess, icp_options(*latest));
      if (!good(r) || r.inlier_share < cfg.relocalise_inlier_share) continue;
      graph.edges.push_back({j, last, r.target_from_source, measurement_information(r)});
      ++graph.loop_edges;
      break;
    }
  }
  if (graph.loop_edges > 0) {
    graph.optimise(inertial.intervals, gravity);
    if (graph.reference >= 0)
      pose = keyframes[size_t(graph.reference)].world_from_camera * frames.back().relative;
  }
}

Tracker::Tracker(const Settings& config) : impl_(std::make_unique<Impl>(config)) {}
Tracker::~Tracker() = default;
Pose Tracker::track(const DepthFrame& frame, std::span<const ImuSample> imu) {
  return impl_->track(frame, imu);
}
Quality Tracker::quality() const { return impl_->quality; }
Coverage Tracker::coverage() const { return impl_->coverage; }
void Tracker::close_loop() { impl_->close_loop(); }
PointCloud Tracker::map() const { return impl_->graph.fused_map(); }
bool Tracker::gravity_aligned() const { return impl_->gravity; }
int Tracker::keyframe_count() const { return int(impl_->graph.keyframes.size()); }
int Tracker::loop_closures() const { return impl_->graph.loop_edges; }

std::vector<Pose> Tracker::trajectory() const {
  const std::vector<Keyframe>& keyframes = impl_->graph.keyframes;
  std::vector<Pose> out;
  out.reserve(impl_->frames.size());
  for (const FrameRecord& f : impl_->frames)
    out.push_back({f.timestamp, f.keyframe >= 0
                                    ? keyframes[size_t(f.keyframe)].world_from_camera * f.relative
                                    : f.relative});
  return out;
}

size_t Tracker::memory_bytes() const {
  return impl_->graph.memory_bytes() + impl_->frames.capacity() * sizeof(FrameRecord) +
         impl_->inertial.intervals.capacity() * sizeof(InertialInterval);
}

}  // namespace hida::tracking
