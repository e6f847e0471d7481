// Small geometry shared by the guidance sources: angle wrapping and the floor <-> wearer frame.
#pragma once

#include <numbers>
#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <Eigen/Core>

#include "hida/guidance/guidance.hpp"

namespace hida::guidance {

// Into (-pi, pi].
inline double wrap_angle(double a) {
  a = std::fmod(a + std::numbers::pi, 2 * std::numbers::pi);
  if (a < 0) a += 2 * std::numbers::pi;
  return a - std::numbers::pi == -std::numbers::pi ? std::numbers::pi : a - std::numbers::pi;
}

struct WearerFrame {
  explicit WearerFrame(const WearerPose& pose)
      : at(pose.x, pose.y), c(std::cos(pose.yaw)), s(std::sin(pose.yaw)) {}
  Eigen::Vector2d to_wearer(const Eigen::Vector2d& floor_xy) const {
    const Eigen::Vector2d d = floor_xy - at;
    return {c * d.x() + s * d.y(), -s * d.x() + c * d.y()};
  }
  Eigen::Vector2d to_floor(const Eigen::Vector2d& wearer_xy) const {
    return at + Eigen::Vector2d(c * wearer_xy.x() - s * wearer_xy.y(),
                                s * wearer_xy.x() + c * wearer_xy.y());
  }
  Eigen::Vector2d at;
  double c, s;
};

// The config's thresholds, else the default, with no model to ask (confidence.cpp).
Confidence config_confidence(const Settings& config);

// Clockwise sector span (first, last) of points around the wearer; `to_wearer` maps an element
// to wearer-frame xy. The points' bearings go into 1-degree bins and the widest empty stretch is
// the way the points are not: the span is the rest (so it may cover more than a half turn). With
// only the vertices of a convex hull, the wearer must stand outside it.
template <typename Points, typename ToWearer>
std::pair<int, int> sector_span(const Points& points, ToWearer to_wearer) {
  constexpr int kBins = 360;
  std::array<bool, kBins> hit{};
  int any = -1;
  for (const auto& p : points) {
    const Eigen::Vector2d q = to_wearer(p);
    const int b = static_cast<int>(
        std::floor((std::atan2(q.y(), q.x()) + std::numbers::pi) / (2 * std::numbers::pi) * kBins));
    any = std::clamp(b, 0, kBins - 1);
    hit[any] = true;
  }
  if (any < 0) return {0, 0};
  int best_len = 0, best_start = 0, run = 0, run_start = 0;
  for (int i = 1; i <= kBins; ++i) {  // circular runs, starting just after a hit bin
    const int b = (any + i) % kBins;
    if (hit[b]) {
      run = 0;
      continue;
    }
    if (run++ == 0) run_start = b;
    if (run > best_len) best_len = run, best_start = run_start;
  }
  if (best_len == 0) return {0, kSectors - 1};  // all around
  auto bearing = [](int b) {
    return (b + 0.5) * (2 * std::numbers::pi / kBins) - std::numbers::pi;
  };
  const int leftmost = (best_start + kBins - 1) % kBins,
            rightmost = (best_start + best_len) % kBins;
  return {sector_of_bearing(bearing(leftmost)), sector_of_bearing(bearing(rightmost))};
}

}  // namespace hida::guidance
