// The RealSense IMU through the kernel's HID sensor-hub IIO drivers (sensor.md section 5):
// iio:deviceN named accel_3d / gyro_3d, buffered capture from /dev/iio:deviceN.
#pragma once

#include <string>
#include <vector>

#include "hida/core/frame.hpp"

namespace hida::sensor {

class Sys;
struct CameraNodes;

// Fills nodes.accel / nodes.gyro with the first accel_3d / gyro_3d IIO devices ("" if none).
void find_iio_imu(Sys& sys, CameraNodes& nodes);

class IioImu {
 public:
  // Enables x/y/z + timestamp scan elements, 200 Hz (vendor selector 2), the monotonic
  // timestamp clock (the clock V4L2 stamps frames with), and opens both buffers non-blocking.
  IioImu(Sys& sys, const std::string& accel_dir, const std::string& gyro_dir);
  ~IioImu();
  IioImu(const IioImu&) = delete;
  IioImu& operator=(const IioImu&) = delete;

  // Appends every sample already buffered: one per gyro record, carrying the latest accel,
  // in the depth camera frame (axes x -1, z -1), m/s^2 and rad/s.
  void read_available(std::vector<ImuSample>& out);

 private:
  struct Channel {
    int fd = -1;
    std::string dir;
    size_t record = 0;  // bytes per scan
    size_t offset[3] = {}, ts_offset = 0;
    int bytes = 4;  // storage of one axis (LRS: int16 in a 32-bit slot)
    bool is_signed = true;
    double scale = 0;  // raw -> SI
  };
  void open_channel(Channel& c, const std::string& dir, const char* kind, double scale);
  double axis(const Channel& c, const uint8_t* rec, int i) const;

  Sys& sys_;
  Channel accel_, gyro_;
  Eigen::Vector3f latest_accel_ = Eigen::Vector3f::Zero();
  std::vector<uint8_t> buf_;
};

}  // namespace hida::sensor
