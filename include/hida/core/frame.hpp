// What the sensor thread produces: depth frames (optionally with a registered colour image)
// and IMU samples, both stamped on the same monotonic clock.
#pragma once

#include <cstdint>
#include <vector>
#include <Eigen/Core>

#include "hida/core/intrinsics.hpp"

namespace hida {

struct DepthFrame {
  int64_t timestamp_ns = 0;  // monotonic, depth clock
  uint64_t sequence = 0;     // frame counter of the source; gaps mean dropped frames
  int width = 0;
  int height = 0;
  float depth_unit = 0.00025f;  // metres per depth count (L515: 0.25 mm)
  CameraIntrinsics intrinsics;
  std::vector<uint16_t> depth;  // row-major, width*height, 0 = no return
  std::vector<uint8_t> rgb;     // empty, or width*height*3 registered to the depth pixels

  bool has_rgb() const { return !rgb.empty(); }
  float depth_m(int u, int v) const { return depth[size_t(v) * width + u] * depth_unit; }
  // Resizes the buffers without shrinking capacity (the ring reuses frames, no per-frame allocation).
  void resize(int w, int h, bool with_rgb);
};

struct ImuSample {
  int64_t timestamp_ns = 0;                         // same clock as DepthFrame::timestamp_ns
  Eigen::Vector3f gyro = Eigen::Vector3f::Zero();   // rad/s, sensor frame
  Eigen::Vector3f accel = Eigen::Vector3f::Zero();  // m/s^2, sensor frame (includes gravity)
};

}  // namespace hida
