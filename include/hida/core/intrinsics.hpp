// Pinhole camera intrinsics with the distortion models depth cameras ship.
// Pixel convention: (u, v) with (0, 0) at the centre of the top-left pixel; +z forward,
// +x right, +y down (the optical frame).
#pragma once

#include <array>
#include <Eigen/Core>

namespace hida {

struct CameraIntrinsics {
  enum class Distortion {
    none,
    brown_conrady,          // OpenCV k1 k2 p1 p2 k3, applied when projecting (TUM fr1/fr2)
    inverse_brown_conrady,  // RealSense: the same polynomial, applied when back-projecting
  };

  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Distortion distortion = Distortion::none;
  std::array<double, 5> coeffs{};  // k1 k2 p1 p2 k3

  bool valid() const { return width > 0 && height > 0 && fx > 0 && fy > 0; }

  // Camera-frame point -> pixel. Points with z <= 0 give NaN.
  Eigen::Vector2d project(const Eigen::Vector3d& p) const;
  // Pixel and depth along the optical axis (metres) -> camera-frame point.
  Eigen::Vector3d back_project(double u, double v, double depth) const;
  // Intrinsics of the image scaled by `s` (pyramid levels: s = 0.5 per level).
  CameraIntrinsics scaled(double s) const;
};
// "none", "brown_conrady", "inverse_brown_conrady": librealsense's names, as files write them.
const char* to_string(CameraIntrinsics::Distortion);

}  // namespace hida
