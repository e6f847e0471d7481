// TumWriter: a recording as a TUM RGB-D folder (what `hida sim` and `hida record` write and
// tum_source.cpp reads back).
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/sensor/sensor.hpp"
#include "image_codec.hpp"

namespace hida::sensor {

namespace {

constexpr double kTumDepthScale = 5000;  // counts per metre

// A frame's image, synced by finish() with all the others before the lists name it: one sync per
// recording instead of one per file (two per frame cost ~50 ms of wall time here).
void write_bytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  write_file_atomically(
      path,
      [&](std::FILE* f) {
        if (std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size())
          fail("%s: short write", path.c_str());
      },
      Sync::later);
}

}  // namespace

std::string tum_stamp(int64_t ns) {
  const int64_t us = ns >= 0 ? (ns + 500) / 1000 : -((-ns + 500) / 1000);
  return strprintf("%s%lld.%06lld", us < 0 ? "-" : "", (long long)(std::llabs(us) / 1000000),
                   (long long)(std::llabs(us) % 1000000));
}

TumWriter::TumWriter(std::string dir) : dir_(std::move(dir)) {
  std::error_code ec;
  for (const std::string& d : {dir_, dir_ + "/depth", dir_ + "/rgb"}) {
    std::filesystem::create_directories(d, ec);
    if (ec || !std::filesystem::is_directory(d))
      fail("%s: cannot create output directory: %s", d.c_str(),
           ec ? ec.message().c_str() : "not a directory");
  }
  const std::string probe = dir_ + "/.hida-write-test";
  FILE* f = std::fopen(probe.c_str(), "wb");
  if (!f) fail("%s: output directory is not writable: %s", dir_.c_str(), std::strerror(errno));
  std::fclose(f);
  std::remove(probe.c_str());
}

void TumWriter::write_frame(const DepthFrame& f) const {
  thread_local std::vector<uint16_t> counts;
  counts.resize(f.depth.size());
  const double scale = double(f.depth_unit) * kTumDepthScale;
  for (size_t i = 0; i < counts.size(); ++i)
    counts[i] = uint16_t(std::min(65535.0, std::round(f.depth[i] * scale)));
  const std::string t = tum_stamp(f.timestamp_ns);
  write_bytes(dir_ + "/depth/" + t + ".png", encode_png_gray16(counts.data(), f.width, f.height));
  if (!f.rgb.empty())
    write_bytes(dir_ + "/rgb/" + t + ".png", encode_png_rgb8(f.rgb.data(), f.width, f.height));
}

void TumWriter::finish(const TumFolderInfo& info, const std::vector<int64_t>& times_ns,
                       bool with_rgb, const std::vector<ImuSample>& imu) const {
  std::string depth = "# depth maps\n# file: '" + info.origin + "'\n# timestamp filename\n";
  std::string rgb = "# color images\n# file: '" + info.origin + "'\n# timestamp filename\n";
  for (int64_t ns : times_ns) {
    const std::string t = tum_stamp(ns);
    depth += t + " depth/" + t + ".png\n";
    rgb += t + " rgb/" + t + ".png\n";
  }
  sync_file_system(dir_);  // every frame on disk before a list names it
  write_text_file_atomically(dir_ + "/depth.txt", depth);
  if (with_rgb) write_text_file_atomically(dir_ + "/rgb.txt", rgb);
  if (!imu.empty()) {
    std::string text = strprintf(
        "# imu, camera optical frame (x right, y down, z forward), %d Hz\n# file: '%s'\n"
        "# timestamp gx gy gz ax ay az (rad/s, m/s^2)\n",
        info.imu_hz, info.origin.c_str());
    for (const ImuSample& s : imu)
      text += strprintf("%.6f %.6f %.6f %.6f %.6f %.6f %.6f\n", s.timestamp_ns * 1e-9, s.gyro.x(),
                        s.gyro.y(), s.gyro.z(), s.accel.x(), s.accel.y(), s.accel.z());
    write_text_file_atomically(dir_ + "/imu.txt", text);
  }
  const CameraIntrinsics& k = info.intrinsics;
  nlohmann::ordered_json j = {{"sensor", info.sensor},
                              {"width", k.width},
                              {"height", k.height},
                              {"fx", k.fx},
                              {"fy", k.fy},
                              {"cx", k.cx},
                              {"cy", k.cy},
                              {"distortion", to_string(k.distortion)},
                              {"coeffs", k.coeffs},
                              {"depth_scale", kTumDepthScale}};
  if (info.depth_min_m > 0) j["depth_min_m"] = info.depth_min_m;
  if (info.depth_max_m > 0) j["depth_max_m"] = info.depth_max_m;
  j["fps"] = info.fps;
  if (!imu.empty()) j["imu_hz"] = info.imu_hz;
  if (info.imu_from_camera_m.size() == 3)
    j["imu_from_camera_translation_m"] = info.imu_from_camera_m;
  write_text_file_atomically(dir_ + "/intrinsics.json", j.dump(2) + "\n");
}

}  // namespace hida::sensor
