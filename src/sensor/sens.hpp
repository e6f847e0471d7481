// ScanNet .sens (version 4; ScanNet/ScanNet SensReader/src/sensorData.h, sensor.md 7.2):
// a reader that indexes the frames of a file and reads each frame's bytes with pread when it is
// decoded (a file cut short meanwhile is a named error, not SIGBUS), and a writer for fixtures
// and for saving scans (raw or zlib_ushort depth, raw or PNG colour).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace hida::sensor {

enum class SensColor : int32_t { unknown = -1, raw = 0, png = 1, jpeg = 2 };
enum class SensDepth : int32_t { unknown = -1, raw_ushort = 0, zlib_ushort = 1, occi_ushort = 2 };

struct SensHeader {
  std::string sensor_name;
  // 4x4, row-major in the file; intrinsic = [fx 0 cx 0; 0 fy cy 0; 0 0 1 0; 0 0 0 1].
  Eigen::Matrix4f color_intrinsic = Eigen::Matrix4f::Identity(),
                  color_extrinsic = Eigen::Matrix4f::Identity();
  Eigen::Matrix4f depth_intrinsic = Eigen::Matrix4f::Identity(),
                  depth_extrinsic = Eigen::Matrix4f::Identity();
  SensColor color_compression = SensColor::raw;
  SensDepth depth_compression = SensDepth::zlib_ushort;
  uint32_t color_width = 0, color_height = 0, depth_width = 0, depth_height = 0;
  float depth_shift = 1000;  // counts per metre
};

struct SensFrame {
  Eigen::Matrix4f camera_to_world = Eigen::Matrix4f::Identity();
  uint64_t color_timestamp = 0, depth_timestamp = 0;  // microseconds by convention
  uint64_t color_offset = 0, color_size = 0;          // compressed bytes, in the file
  uint64_t depth_offset = 0, depth_size = 0;
  uint64_t offset = 0;  // of the frame record in the file
};

struct SensImu {
  double rotation_rate[3], acceleration[3], magnetic_field[3], attitude[3], gravity[3];
  uint64_t timestamp;
};

class RandomAccessFile;

class SensReader {
 public:
  explicit SensReader(const std::string& path);                  // throws hida::Error
  SensReader(std::span<const uint8_t> bytes, std::string name);  // `bytes` must outlive it
  ~SensReader();
  const SensHeader& header() const { return header_; }
  const std::vector<SensFrame>& frames() const { return frames_; }
  const std::vector<SensImu>& imu() const { return imu_; }
  // Decompresses one frame's depth into w*h counts.
  void decode_depth(const SensFrame& f, std::vector<uint16_t>& out) const;
  // One frame's colour bytes as stored (raw, PNG or JPEG).
  void read_color(const SensFrame& f, std::vector<uint8_t>& out) const;
  const std::string& name() const { return name_; }

 private:
  void index();
  std::unique_ptr<RandomAccessFile> file_;
  mutable std::vector<uint8_t> scratch_;  // one frame's compressed depth
  std::string name_;
  SensHeader header_;
  std::vector<SensFrame> frames_;
  std::vector<SensImu> imu_;
};

struct SensFrameInput {
  Eigen::Matrix4f camera_to_world = Eigen::Matrix4f::Identity();
  uint64_t color_timestamp = 0, depth_timestamp = 0;
  std::vector<uint16_t> depth;  // depth_width * depth_height
  std::vector<uint8_t> rgb;     // color_width * color_height * 3
};

// Writes a version-4 file, compressing each frame per the header's codes (raw or zlib_ushort
// depth; raw or png colour). Throws hida::Error on a code it cannot write.
void write_sens(const std::string& path, const SensHeader& header,
                const std::vector<SensFrameInput>& frames, const std::vector<SensImu>& imu = {});

}  // namespace hida::sensor
