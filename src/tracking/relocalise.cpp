// Relocalisation: after a loss, the frame against the stored keyframes from where the wearer
// stands, else against views of the fused map; each answer must agree in depth with the map.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "hida/core/log.hpp"
#include "tracker_impl.hpp"

namespace hida::tracking {

namespace {

// A relocalised pose is trusted when nearly all of what the frame and the map both see lies at
// the map's depth (a wrong pose shows as conflicts), over a little of the frame: a wearer who
// turned during a blackout may face a view the map barely covers.
constexpr float kTrustedAgreeShare = 0.8f;
constexpr float kTrustedOverlapShare = 0.03f;
// A distinct map pose agreeing nearly as well as the best makes the answer ambiguous (a box
// room's walls look alike at 90 degrees): its share of agreeing points and their count against
// the best's.
constexpr float kRivalAgreeShare = 0.7f;
constexpr double kRivalAgreeRatio = 0.7;

// Enough of the frame seen by the map too, and nearly all of it at the map's depth.
bool trusted(const ViewAgreement& a) {
  return a.agree_share() >= kTrustedAgreeShare && a.overlap_share() >= kTrustedOverlapShare;
}

}  // namespace

// The free-space check of a relocalisation: the frame against the map rendered from its pose,
// one level above the finest ICP level.
bool Tracker::Impl::agrees_with_map(const Pyramid& src, const Eigen::Isometry3d& pose) {
  const IcpOptions o = icp_options(src);
  const int level = std::min(o.finest_level + 1, int(src.levels.size()) - 1);
  if (level < 0 || graph.map_points() == 0) return false;
  PyramidLevel view;
  graph.render_view(src.levels[size_t(level)], pose, view);
  const ViewAgreement a = agreement(src.levels[size_t(level)], view,
                                    pose.linear().transpose() * motion.body_axis(up, gravity));
  log::debug(
      "tracking: relocalisation check: %d of %d points agree with the map (%.0f %% of the frame)",
      a.agree, a.overlap, 100.0 * a.overlap_share());
  return trusted(a);
}

// The frame against the stored keyframes, from where the wearer stands: the predicted pose
// turned about the vertical by 0, +-15, +-30, ... degrees, each tried coarsely against the
// keyframe looking most that way; the best few are refined over the whole pyramid.
bool Tracker::Impl::relocalise(const Pyramid& src, const Eigen::Isometry3d& predicted, int64_t t_ns,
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
  const Eigen::Vector3d vertical = motion.body_axis(up, gravity);
  for (int s = 0; s <= 2 * steps; ++s) {
    const double yaw = (s % 2 ? 1 : -1) * ((s + 1) / 2) * 15 * kDeg;  // 0, +15, -15, +30, ...
    const Eigen::Isometry3d guess = motion.turned(predicted, yaw, vertical);
    const int k = graph.nearest_keyframe(guess, -1, 40 * kDeg, 1.0);
    if (k < 0) continue;
    const IcpResult r =
        align(src, *graph.pyramid_of(k),
              graph.keyframes[size_t(k)].world_from_camera.inverse() * guess, coarse);
    if (r.solved) hyps.push_back({k, r});
  }
  std::sort(hyps.begin(), hyps.end(), [](const Hypothesis& a, const Hypothesis& b) {
    return a.coarse.inlier_share > b.coarse.inlier_share;
  });
  bool found = false;
  for (size_t i = 0; i < std::min<size_t>(3, hyps.size()); ++i) {
    const IcpResult r = align(src, *graph.pyramid_of(hyps[i].keyframe),
                              hyps[i].coarse.target_from_source, icp_options(src));
    if (!good(r) || r.inlier_share < cfg.relocalise_inlier_share) continue;
    const Eigen::Isometry3d pose =
        graph.keyframes[size_t(hyps[i].keyframe)].world_from_camera * r.target_from_source;
    if (!motion.plausible(pose, predicted, double(t_ns - last_good_ns) * 1e-9, have_gyro_now,
                          true) ||
        !agrees_with_map(src, pose))
      continue;
    if (found && r.inlier_share <= out.inlier_share) continue;
    out = r;
    graph.reference = hyps[i].keyframe;
    found = true;
  }
  // The map search renders the map some fifty times: at most five a second.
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
// left.
bool Tracker::Impl::relocalise_in_map(const Pyramid& src, const Eigen::Isometry3d& held,
                                      int64_t t_ns, IcpResult& out) {
  const IcpOptions full = icp_options(src);
  const int coarsest = std::min(full.coarsest_level, int(src.levels.size()) - 1);
  if (coarsest < full.finest_level || graph.map_points() == 0) return false;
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
  const Eigen::Vector3d vertical = motion.body_axis(up, gravity);
  const Eigen::Vector3d axis = held.linear().transpose() * vertical;  // camera frame
  for (int step = 0; step < 24; ++step) {
    const Eigen::Isometry3d guess = motion.turned(held, step * 15 * kDeg, vertical);
    graph.render_view(coarse, guess, coarse_view);
    const IcpResult r =
        align(src, view, Eigen::Isometry3d::Identity(), options(guess, coarsest, coarsest));
    if (!r.solved) continue;
    const Eigen::Isometry3d pose = rigid(guess * r.target_from_source);
    // A belt camera stays upright: what tilted away from the body's axis has rolled into a
    // wrong minimum (a room's walls look alike upside down).
    const double tilt =
        std::acos(std::clamp(axis.dot(pose.linear().transpose() * vertical), -1.0, 1.0));
    if (tilt > 10 * kDeg) continue;
    graph.render_view(coarse, pose, coarse_view);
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
  // resolution: the 2 cm map alone is too coarse for it.
  const int k = graph.nearest_keyframe(best->pose, -1, std::numbers::pi,
                                       std::numeric_limits<double>::infinity());
  const Eigen::Isometry3d& kf = graph.keyframes[size_t(k)].world_from_camera;
  const IcpResult r = align(src, *graph.pyramid_of(k), kf.inverse() * best->pose,
                            options(best->pose, full.finest_level, coarsest));
  if (!r.solved) return false;
  const Eigen::Isometry3d pose = kf * r.target_from_source;
  if (!motion.plausible(pose, held, double(t_ns - last_good_ns) * 1e-9, have_gyro_now, true) ||
      !agrees_with_map(src, pose))
    return false;
  log::info("tracking: relocalised in the map at t = %.3f s, %.1f degrees from where it was lost",
            double(t_ns) * 1e-9, angle_of(held.linear().transpose() * pose.linear()) / kDeg);
  out = r;
  graph.reference = k;
  return true;
}

}  // namespace hida::tracking
