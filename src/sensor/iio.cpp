#include "iio.hpp"

#include <numbers>
#include <fcntl.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "hida/core/error.hpp"
#include "v4l2.hpp"

namespace hida::sensor {

namespace {

const std::string kIioRoot = "/sys/bus/iio/devices/";

// "le:s16/32>>0" -> signed, 16 real bits, 32 storage bits.
bool parse_type(const std::string& t, bool& is_signed, int& storage_bytes) {
  char endian[3] = {}, sign = 0;
  int bits = 0, storage = 0, shift = 0;
  if (std::sscanf(t.c_str(), "%2[bl]e:%c%d/%d>>%d", endian, &sign, &bits, &storage, &shift) < 4)
    return false;
  if (endian[0] != 'l' || (storage != 16 && storage != 32 && storage != 64)) return false;
  is_signed = sign == 's';
  storage_bytes = storage / 8;
  return true;
}

}  // namespace

void find_iio_imu(Sys& sys, CameraNodes& nodes) {
  std::vector<std::string> names = sys.list_dir(kIioRoot);
  std::sort(names.begin(), names.end());
  for (const std::string& n : names) {
    std::string name;
    if (!sys.read_file(kIioRoot + n + "/name", name)) continue;
    if (name == "accel_3d" && nodes.accel.empty()) nodes.accel = kIioRoot + n;
    if (name == "gyro_3d" && nodes.gyro.empty()) nodes.gyro = kIioRoot + n;
  }
}

IioImu::IioImu(Sys& sys, const std::string& accel_dir, const std::string& gyro_dir) : sys_(sys) {
  try {
    // accel: 0.001 g per count; gyro: 0.1 deg/s per count (LRS motion-transform).
    open_channel(accel_, accel_dir, "accel", 0.001 * 9.80665);
    open_channel(gyro_, gyro_dir, "anglvel", 0.1 * std::numbers::pi / 180.0);
  } catch (...) {
    if (accel_.fd >= 0) sys_.close(accel_.fd);
    if (gyro_.fd >= 0) sys_.close(gyro_.fd);
    throw;
  }
}

IioImu::~IioImu() {
  for (Channel* c : {&accel_, &gyro_}) {
    if (c->fd < 0) continue;
    sys_.write_file(c->dir + "/buffer/enable", "0");
    sys_.close(c->fd);
  }
}

void IioImu::open_channel(Channel& c, const std::string& dir, const char* kind, double scale) {
  c.dir = dir;
  c.scale = scale;
  const std::string scan = dir + "/scan_elements/";
  sys_.write_file(dir + "/buffer/enable", "0");
  // Scan layout: enabled channels in index order, each aligned to its own size.
  struct El {
    int index;
    std::string name;
    int bytes;
  };
  std::vector<El> els;
  const char* axes[3] = {"x", "y", "z"};
  for (int i = 0; i < 4; ++i) {
    const std::string base = i < 3 ? strprintf("in_%s_%s", kind, axes[i]) : "in_timestamp";
    std::string type, index;
    if (!sys_.write_file(scan + base + "_en", "1") ||
        !sys_.read_file(scan + base + "_type", type) ||
        !sys_.read_file(scan + base + "_index", index))
      fail("%s: no scan element %s", dir.c_str(), base.c_str());
    bool is_signed = true;
    int bytes = 0;
    if (!parse_type(type, is_signed, bytes))
      fail("%s: unsupported %s_type '%s'", dir.c_str(), base.c_str(), type.c_str());
    if (i < 3) {
      c.bytes = bytes;
      c.is_signed = is_signed;
    }
    els.push_back({std::atoi(index.c_str()), base, bytes});
  }
  std::sort(els.begin(), els.end(), [](const El& a, const El& b) { return a.index < b.index; });
  size_t off = 0;
  for (const El& e : els) {
    off = (off + e.bytes - 1) / e.bytes * e.bytes;
    for (int i = 0; i < 3; ++i)
      if (e.name == strprintf("in_%s_%s", kind, axes[i])) c.offset[i] = off;
    if (e.name == "in_timestamp") c.ts_offset = off;
    off += e.bytes;
  }
  c.record = (off + 7) / 8 * 8;
  // 200 Hz: the HID hub takes the vendor selector 2, not Hz (sensor.md section 5).
  bool rate_set = false;
  for (const std::string& f : sys_.list_dir(dir))
    if (f.find("sampling_frequency") != std::string::npos &&
        f.find("available") == std::string::npos)
      rate_set |= sys_.write_file(dir + "/" + f, "2");
  if (!rate_set) fail("%s: no sampling_frequency attribute", dir.c_str());
  sys_.write_file(dir + "/current_timestamp_clock", "monotonic");
  sys_.write_file(dir + "/buffer/length", "128");
  if (!sys_.write_file(dir + "/buffer/enable", "1"))
    fail("%s: cannot enable the buffer", dir.c_str());
  const std::string dev = "/dev/" + dir.substr(dir.find_last_of('/') + 1);
  c.fd = sys_.open(dev, O_RDONLY | O_NONBLOCK);
  if (c.fd < 0) fail("%s: cannot open: %s", dev.c_str(), std::strerror(errno));
}

double IioImu::axis(const Channel& c, const uint8_t* rec, int i) const {
  const uint8_t* p = rec + c.offset[i];
  int64_t v = 0;
  if (c.bytes == 2) {
    int16_t s;
    std::memcpy(&s, p, 2);
    v = c.is_signed ? s : uint16_t(s);
  } else {
    // LRS: the value is an int16 held in a 32-bit slot.
    int32_t s;
    std::memcpy(&s, p, 4);
    v = c.is_signed ? int16_t(s & 0xffff) : (s & 0xffff);
  }
  return double(v) * c.scale;
}

void IioImu::read_available(std::vector<ImuSample>& out) {
  // Accel first so a gyro sample carries the freshest acceleration.
  for (Channel* c : {&accel_, &gyro_}) {
    buf_.resize(c->record * 64);
    for (;;) {
      const ssize_t n = sys_.read(c->fd, buf_.data(), buf_.size());
      if (n <= 0) break;  // EAGAIN: nothing more buffered
      for (size_t at = 0; at + c->record <= size_t(n); at += c->record) {
        const uint8_t* rec = buf_.data() + at;
        // Raw IMU axes to the depth camera frame: diag(-1, 1, -1).
        const Eigen::Vector3f v(float(-axis(*c, rec, 0)), float(axis(*c, rec, 1)),
                                float(-axis(*c, rec, 2)));
        if (c == &accel_) {
          latest_accel_ = v;
          continue;
        }
        ImuSample s;
        std::memcpy(&s.timestamp_ns, rec + c->ts_offset, 8);
        s.gyro = v;
        s.accel = latest_accel_;
        out.push_back(s);
      }
      if (size_t(n) < buf_.size()) break;
    }
  }
}

}  // namespace hida::sensor
