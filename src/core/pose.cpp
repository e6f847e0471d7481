#include "hida/core/pose.hpp"

#include <cmath>
#include <sstream>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"

namespace hida {

std::vector<Pose> read_tum_trajectory(const std::string& path) {
  std::istringstream in(read_text_file(path));  // the bounded read: a device is not read for ever
  std::vector<Pose> poses;
  std::string line;
  for (int lineno = 1; std::getline(in, line); ++lineno) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    for (char& c : line)
      if (c == ',' || c == '\t') c = ' ';
    std::istringstream ss(line);
    double t, tx, ty, tz, qx, qy, qz, qw;
    if (!(ss >> t >> tx >> ty >> tz >> qx >> qy >> qz >> qw))
      fail("%s:%d: expected 'timestamp tx ty tz qx qy qz qw'", path.c_str(), lineno);
    Eigen::Quaterniond q(qw, qx, qy, qz);
    const double norm = q.norm();
    if (!std::isfinite(norm) || std::abs(norm - 1) > 1e-2 || !std::isfinite(tx + ty + tz + t))
      fail("%s:%d: not a finite unit quaternion and position", path.c_str(), lineno);
    Pose p;
    p.timestamp = t;
    p.world_from_sensor = Eigen::Isometry3d::Identity();
    p.world_from_sensor.linear() = q.normalized().toRotationMatrix();
    p.world_from_sensor.translation() = Eigen::Vector3d(tx, ty, tz);
    poses.push_back(p);
  }
  return poses;
}

std::string format_tum_line(const Pose& p) {
  // The nearest unit quaternion: a rotation composed over thousands of frames drifts off
  // orthonormal, and the file must always read back.
  const Eigen::Quaterniond q = Eigen::Quaterniond(p.world_from_sensor.linear()).normalized();
  const Eigen::Vector3d t = p.world_from_sensor.translation();
  return strprintf("%.6f %.6f %.6f %.6f %.7f %.7f %.7f %.7f", p.timestamp, t.x(), t.y(), t.z(),
                   q.x(), q.y(), q.z(), q.w());
}

void write_tum_trajectory(const std::string& path, const std::vector<Pose>& poses) {
  std::string text = "# timestamp tx ty tz qx qy qz qw\n";
  for (const Pose& p : poses) text += format_tum_line(p) + "\n";
  write_text_file_atomically(path, text);
}

}  // namespace hida
