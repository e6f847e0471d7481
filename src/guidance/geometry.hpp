// Small geometry shared by the guidance sources: angle wrapping and the floor <-> wearer frame.
#pragma once

#include <cmath>
#include <Eigen/Core>

#include "hida/guidance/guidance.hpp"

namespace hida::guidance {

inline constexpr double kPi = 3.14159265358979323846;

// Into (-pi, pi].
inline double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi == -kPi ? kPi : a - kPi;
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

}  // namespace hida::guidance
