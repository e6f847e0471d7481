// Depth frame -> coarse-to-fine pyramid of organised camera-frame points and normals.
#pragma once

#include <array>
#include <cstdint>
#include <vector>
#include <Eigen/Core>

#include "hida/core/frame.hpp"

namespace hida::tracking {

// One pyramid level: a pinhole image of points in the camera frame. An invalid point or
// normal has x = NaN, and every consumer tests it first, so NaN never reaches a solver.
struct PyramidLevel {
  int width = 0, height = 0;
  float fx = 0, fy = 0, cx = 0, cy = 0;
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> normals;  // unit, facing the camera

  bool has_point(size_t i) const { return points[i].x() == points[i].x(); }
  bool has_normal(size_t i) const { return normals[i].x() == normals[i].x(); }
  bool valid(size_t i) const { return has_point(i) && has_normal(i); }
};

struct Pyramid {
  std::vector<PyramidLevel> levels;         // [0] = full resolution
  std::vector<std::array<uint8_t, 3>> rgb;  // empty, or one per level-0 pixel
  int valid_points = 0;                     // level 0 points with a normal
  size_t memory_bytes() const;
};

// Turns frames into pyramids. Depth outside [min, max] metres, zero depth and a non-finite
// depth unit are invalid. Lens distortion is resampled away once (nearest pixel, cached per
// intrinsics), so everything downstream is a plain pinhole.
class PyramidBuilder {
 public:
  PyramidBuilder(double min_depth_m, double max_depth_m)
      : min_m_(min_depth_m), max_m_(max_depth_m) {}
  Pyramid build(const DepthFrame& frame, int levels);

 private:
  double min_m_, max_m_;
  CameraIntrinsics remap_for_{};  // intrinsics the remap table was made for
  std::vector<int32_t> remap_;    // pinhole pixel -> source pixel, -1 outside the image
};

}  // namespace hida::tracking
