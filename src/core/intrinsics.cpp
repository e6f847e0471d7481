#include "hida/core/intrinsics.hpp"

#include <cmath>
#include <limits>

namespace hida {

namespace {
// Brown–Conrady polynomial on normalised coordinates (OpenCV's and RealSense's formula).
Eigen::Vector2d distort(const std::array<double, 5>& k, double x, double y) {
  const double r2 = x * x + y * y;
  const double f = 1 + k[0] * r2 + k[1] * r2 * r2 + k[4] * r2 * r2 * r2;
  return {x * f + 2 * k[2] * x * y + k[3] * (r2 + 2 * x * x),
          y * f + 2 * k[3] * x * y + k[2] * (r2 + 2 * y * y)};
}

// Inverts distort() by fixed-point iteration (as OpenCV's undistortPoints does); 10 rounds are
// far below a pixel for the mild lenses of depth cameras.
Eigen::Vector2d undistort(const std::array<double, 5>& k, double xd, double yd) {
  double x = xd, y = yd;
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector2d d = distort(k, x, y);
    x += xd - d.x();
    y += yd - d.y();
  }
  return {x, y};
}
}  // namespace

Eigen::Vector2d CameraIntrinsics::project(const Eigen::Vector3d& p) const {
  if (!(p.z() > 0)) return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector2d n{p.x() / p.z(), p.y() / p.z()};
  if (distortion == Distortion::brown_conrady) n = distort(coeffs, n.x(), n.y());
  else if (distortion == Distortion::inverse_brown_conrady) n = undistort(coeffs, n.x(), n.y());
  return {fx * n.x() + cx, fy * n.y() + cy};
}

Eigen::Vector3d CameraIntrinsics::back_project(double u, double v, double depth) const {
  Eigen::Vector2d n{(u - cx) / fx, (v - cy) / fy};
  if (distortion == Distortion::brown_conrady) n = undistort(coeffs, n.x(), n.y());
  else if (distortion == Distortion::inverse_brown_conrady) n = distort(coeffs, n.x(), n.y());
  return {n.x() * depth, n.y() * depth, depth};
}

CameraIntrinsics CameraIntrinsics::scaled(double s) const {
  CameraIntrinsics k = *this;
  k.width = int(std::lround(width * s));
  k.height = int(std::lround(height * s));
  k.fx = fx * s;
  k.fy = fy * s;
  // Pixel centres: u' + 0.5 = s (u + 0.5).
  k.cx = (cx + 0.5) * s - 0.5;
  k.cy = (cy + 0.5) * s - 0.5;
  return k;
}

const char* to_string(CameraIntrinsics::Distortion d) {
  switch (d) {
    case CameraIntrinsics::Distortion::none: return "none";
    case CameraIntrinsics::Distortion::brown_conrady: return "brown_conrady";
    case CameraIntrinsics::Distortion::inverse_brown_conrady: return "inverse_brown_conrady";
  }
  return "none";
}

}  // namespace hida
