// Timestamped SE(3) poses and TUM trajectory files ("timestamp tx ty tz qx qy qz qw").
#pragma once

#include <numbers>
#include <string>
#include <vector>
#include <Eigen/Geometry>

namespace hida {

inline constexpr double kDeg = std::numbers::pi / 180;  // radians per degree

struct Pose {
  double timestamp = 0;  // seconds
  Eigen::Isometry3d world_from_sensor = Eigen::Isometry3d::Identity();
};

// Reads a TUM trajectory; '#' lines and blank lines are skipped. Throws hida::Error naming the
// file and line of anything malformed.
std::vector<Pose> read_tum_trajectory(const std::string& path);
void write_tum_trajectory(const std::string& path, const std::vector<Pose>& poses);
std::string format_tum_line(const Pose& pose);

}  // namespace hida
