// A scripted fake RealSense behind the driver's Sys seam: sysfs, V4L2 ioctls (format
// negotiation, buffer queue/dequeue in FIFO order), the HWM extension unit, IIO buffers, and
// faults on cue (EAGAIN, short payload, ENODEV mid-stream, unplug/replug). It counts open fds and
// mapped buffers so tests can prove nothing leaks. Thread-safe: the sensor thread drives it
// while the test edits the script.
#pragma once

#include <fcntl.h>
#include <linux/usb/video.h>
#include <linux/uvcvideo.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <cerrno>
#include <algorithm>
#include <chrono>
#include <cstring>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <zlib.h>

#include "hida/core/error.hpp"
#include "sensor/v4l2.hpp"

namespace hida::sensor::test {

class FakeCamera : public Sys {
 public:
  enum class Step { frame, short_frame, eagain, enodev };

  // Output (landscape) size; the L515 depth pin offers the portrait raw size raw_w x raw_h.
  int width = 8, height = 6;
  uint16_t pid = 0x0B64;
  bool l500 = true;
  bool adjust_format = false;  // S_FMT answers with another size instead of EINVAL
  bool with_imu = false;
  uint32_t stride_pad = 4;  // bytesperline = raw_w * 2 + stride_pad
  std::function<std::vector<uint8_t>(uint32_t opcode, const std::vector<uint8_t>& request)> hwm;

  FakeCamera() {
    hwm = [this](uint32_t op, const std::vector<uint8_t>& req) { return good_reply(op, req); };
  }

  int raw_w() const { return l500 ? height : width; }
  int raw_h() const { return l500 ? width : height; }
  // Raw pixel (row r, column c) of frame `seq`.
  static uint16_t raw_value(int r, int c, uint32_t seq) {
    return uint16_t(1000 * (seq % 8) + 100 * r + c);
  }

  // --- script ---
  void push(Step s, int n = 1) {
    std::lock_guard l(m_);
    for (int i = 0; i < n; ++i) script_.push_back(s);
  }
  void unplug() {
    std::lock_guard l(m_);
    unplugged_ = true;
    for (auto& [fd, st] : fds_) st.dead = true;
  }
  void replug() {
    std::lock_guard l(m_);
    unplugged_ = false;
  }
  void push_imu(int64_t t_ns, int16_t gx, int16_t ax) {
    std::lock_guard l(m_);
    imu_records_[0].push_back(record(t_ns, ax));  // accel device
    imu_records_[1].push_back(record(t_ns, gx));  // gyro device
  }

  // --- inspection ---
  int open_fds() const {
    std::lock_guard l(m_);
    return int(fds_.size());
  }
  int mapped() const {
    std::lock_guard l(m_);
    return int(maps_.size());
  }
  std::vector<std::string> log() const {
    std::lock_guard l(m_);
    return log_;
  }
  std::vector<uint32_t> opcodes() const {
    std::lock_guard l(m_);
    return opcodes_;
  }
  std::map<std::string, std::string> written() const {
    std::lock_guard l(m_);
    return written_;
  }
  std::vector<uint8_t> last_request(uint32_t op) const {
    std::lock_guard l(m_);
    return requests_.at(op);
  }

  // A valid reply for the commands the driver sends (sensor.md 3.2-3.3).
  std::vector<uint8_t> good_reply(uint32_t op, const std::vector<uint8_t>&) const {
    std::vector<uint8_t> payload;
    if (op == kHwmGvd) {
      payload.assign(100, 0);
      payload[12] = 1;
      payload[13] = 8;
      payload[14] = 5;
      payload[15] = 1;  // FW 1.5.8.1
    } else if (op == kHwmDepthIntrinsics) {
      payload.assign(16 + 112, 0);
      payload[15] = 1;
      auto model = [&](size_t at, uint32_t w, uint32_t h, float fx, float fy, float px, float py,
                       float znorm) {
        std::memcpy(&payload[at], &w, 4);
        std::memcpy(&payload[at + 4], &h, 4);
        const float v[4] = {fx, fy, px, py};
        std::memcpy(&payload[at + 8], v, 16);
        std::memcpy(&payload[at + 52], &znorm, 4);
      };
      // Raw model portrait, world model landscape: the driver must match by size.
      model(16, uint32_t(height), uint32_t(width), 6.1f, 6.3f, 2.4f, 3.6f, 4.0f);
      model(16 + 56, uint32_t(width), uint32_t(height), 6.3f, 6.1f, 3.4f, 2.6f, 4.0f);
    } else if (op == kHwmGetCalibrationTable) {
      std::vector<float> rect(16 * 4, 0.f);
      const float full_hd[4] = {1380.f, 1381.f, 955.f, 541.f};  // 1920x1080, scaled to any size
      std::copy_n(full_hd, 4, rect.begin());
      payload = d400_table(rect, 50.f);
    }
    return reply(op, payload);
  }
  // A D400 coefficients table (GETINTCAL 25) as librealsense lays it out: 16-byte header with the
  // CRC-32 of the rest at byte 12, the baseline at byte 160, fx, fy, ppx, ppy of resolution i at
  // byte 256 + 16 i, 576 bytes in all.
  static std::vector<uint8_t> d400_table(const std::vector<float>& rect, float baseline_mm) {
    std::vector<uint8_t> t(576, 0);
    const uint16_t version = 0x0200, type = 25;  // version is big-endian there
    std::memcpy(&t[0], &version, 2);
    std::memcpy(&t[2], &type, 2);
    const uint32_t size = uint32_t(t.size() - 16);
    std::memcpy(&t[4], &size, 4);
    std::memcpy(&t[160], &baseline_mm, 4);
    std::memcpy(&t[256], rect.data(), std::min<size_t>(rect.size(), 64) * 4);
    seal_d400_table(t);
    return t;
  }
  static void seal_d400_table(std::vector<uint8_t>& t) {
    const uint32_t crc = uint32_t(crc32(0L, t.data() + 16, uInt(t.size() - 16)));
    std::memcpy(&t[12], &crc, 4);
  }
  static std::vector<uint8_t> reply(uint32_t echo, const std::vector<uint8_t>& payload,
                                    int64_t length = -1) {
    std::vector<uint8_t> r(kHwmPacket, 0);
    std::memcpy(r.data(), &echo, 4);
    // copy, not memcpy: an empty payload's data() may be null, which memcpy must not get
    std::copy_n(payload.begin(), std::min<size_t>(payload.size(), 1016), r.begin() + 4);
    const uint32_t len = length >= 0 ? uint32_t(length) : uint32_t(payload.size());
    std::memcpy(r.data() + 1020, &len, 4);
    return r;
  }

  // --- Sys ---
  int open(const std::string& path, int) override {
    std::lock_guard l(m_);
    if (unplugged_ || !known_node(path)) {
      errno = ENOENT;
      return -1;
    }
    const int fd = next_fd_++;
    fds_[fd].path = path;
    return fd;
  }
  int close(int fd) override {
    std::lock_guard l(m_);
    if (!fds_.erase(fd)) {
      errno = EBADF;
      return -1;
    }
    return 0;
  }
  void* mmap(size_t length, int fd, off_t offset) override {
    std::lock_guard l(m_);
    auto it = fds_.find(fd);
    const size_t i = size_t(offset) / kPage;
    if (it == fds_.end() || i >= it->second.buffers.size() ||
        length != it->second.buffers[i].data.size()) {
      errno = EINVAL;
      return MAP_FAILED;
    }
    void* p = it->second.buffers[i].data.data();
    maps_.insert(p);
    return p;
  }
  int munmap(void* addr, size_t) override {
    std::lock_guard l(m_);
    if (!maps_.erase(addr)) {
      errno = EINVAL;
      return -1;
    }
    return 0;
  }
  int poll(int fd, int timeout_ms, short& revents) override {
    {
      std::lock_guard l(m_);
      auto it = fds_.find(fd);
      revents = 0;
      if (it == fds_.end()) {
        revents = POLLNVAL;
        return 1;
      }
      if (it->second.dead) {
        revents = POLLERR;
        return 1;
      }
      if (!script_.empty()) {
        revents = POLLIN;
        return 1;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));  // a stalled stream
    return 0;
  }
  ssize_t read(int fd, void* buf, size_t n) override {
    std::lock_guard l(m_);
    auto it = fds_.find(fd);
    if (it == fds_.end()) {
      errno = EBADF;
      return -1;
    }
    const int dev = it->second.path == "/dev/iio:device0" ? 0 : 1;
    auto& q = imu_records_[dev];
    size_t out = 0;
    while (!q.empty() && out + q.front().size() <= n) {
      std::memcpy(static_cast<uint8_t*>(buf) + out, q.front().data(), q.front().size());
      out += q.front().size();
      q.pop_front();
    }
    if (out == 0) {
      errno = EAGAIN;
      return -1;
    }
    return ssize_t(out);
  }
  bool read_file(const std::string& path, std::string& out) override {
    std::lock_guard l(m_);
    const std::string v4l = "/sys/class/video4linux/";
    if (path == v4l + "video0/device/modalias" || path == v4l + "video1/device/modalias" ||
        path == v4l + "video2/device/modalias") {
      out = hida::strprintf("usb:v8086p%04Xd0100dcEFdsc02dp01ic0Eisc01ip00in00", pid);
      return true;
    }
    if (path.find("/device/../busnum") != std::string::npos) return out = "2", true;
    if (path.find("/device/../devpath") != std::string::npos) return out = "1.4", true;
    if (path.find("/device/../serial") != std::string::npos) return out = "f0245678\n", true;
    if (path.find("/device/../speed") != std::string::npos) return out = "5000\n", true;
    if (path.find("/sys/bus/iio/devices/iio:device") == 0 && with_imu) {
      if (path.size() > 5 && path.compare(path.size() - 5, 5, "/name") == 0)
        return out = path.find("device0") != std::string::npos ? "accel_3d" : "gyro_3d", true;
      if (path.find("_type") != std::string::npos)
        return out = path.find("timestamp") != std::string::npos ? "le:s64/64>>0" : "le:s16/32>>0",
               true;
      if (path.find("_index") != std::string::npos) {
        const char axis = path[path.find("_index") - 1];
        out = path.find("timestamp") != std::string::npos
                  ? "3"
                  : std::string(1, char('0' + (axis - 'x')));
        return true;
      }
    }
    return false;
  }
  bool write_file(const std::string& path, const std::string& value) override {
    std::lock_guard l(m_);
    if (path.find("/sys/bus/iio/devices/iio:device") != 0 || !with_imu) return false;
    written_[path] = value;
    return true;
  }
  std::vector<std::string> list_dir(const std::string& path) override {
    if (path == "/sys/class/video4linux/") return {"video2", "video0", "video1", "vbi0"};
    if (path == "/sys/bus/iio/devices/" && with_imu) return {"iio:device1", "iio:device0"};
    if (path.find("/sys/bus/iio/devices/iio:device") == 0 && with_imu)
      return {"name", "buffer", "scan_elements", "in_accel_sampling_frequency",
              "in_anglvel_sampling_frequency"};
    return {};
  }

  int ioctl(int fd, unsigned long req, void* arg) override {
    std::lock_guard l(m_);
    auto it = fds_.find(fd);
    if (it == fds_.end()) return err(EBADF);
    Fd& f = it->second;
    if (f.dead && req != VIDIOC_STREAMOFF && req != VIDIOC_REQBUFS) return err(ENODEV);
    const bool depth = f.path == "/dev/video0";
    switch (req) {
      case VIDIOC_QUERYCAP: {
        auto* cap = static_cast<v4l2_capability*>(arg);
        cap->capabilities = V4L2_CAP_DEVICE_CAPS | V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_META_CAPTURE |
                            V4L2_CAP_STREAMING;
        cap->device_caps = f.path == "/dev/video1" ? V4L2_CAP_META_CAPTURE
                                                   : V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* d = static_cast<v4l2_fmtdesc*>(arg);
        const std::vector<uint32_t> fmts = depth ? std::vector<uint32_t>{V4L2_PIX_FMT_Z16}
                                                 : std::vector<uint32_t>{V4L2_PIX_FMT_GREY};
        if (d->index >= fmts.size()) return err(EINVAL);
        d->pixelformat = fmts[d->index];
        return 0;
      }
      case VIDIOC_S_FMT: {
        auto* fm = static_cast<v4l2_format*>(arg);
        const uint32_t want = depth ? V4L2_PIX_FMT_Z16 : V4L2_PIX_FMT_GREY;
        const bool ok = fm->fmt.pix.pixelformat == want && int(fm->fmt.pix.width) == raw_w() &&
                        int(fm->fmt.pix.height) == raw_h();
        log_.push_back(hida::strprintf("S_FMT %s %.4s %ux%u", f.path.c_str(),
                                       reinterpret_cast<const char*>(&fm->fmt.pix.pixelformat),
                                       fm->fmt.pix.width, fm->fmt.pix.height));
        if (!ok && !adjust_format) return err(EINVAL);
        fm->fmt.pix.pixelformat = want;
        fm->fmt.pix.width = uint32_t(raw_w());
        fm->fmt.pix.height = uint32_t(raw_h());
        fm->fmt.pix.bytesperline = uint32_t(raw_w()) * (depth ? 2 : 1) + stride_pad;
        fm->fmt.pix.sizeimage = fm->fmt.pix.bytesperline * uint32_t(raw_h());
        f.bytesperline = fm->fmt.pix.bytesperline;
        f.sizeimage = fm->fmt.pix.sizeimage;
        return 0;
      }
      case VIDIOC_S_PARM: return 0;
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        for (auto& b : f.buffers)
          if (maps_.count(b.data.data())) return err(EBUSY);  // the kernel refuses while mapped
        f.buffers.clear();
        f.queue.clear();
        f.streaming = false;
        if (r->count == 0) return 0;
        r->count = std::min<uint32_t>(r->count, 8);
        f.buffers.resize(r->count);
        for (auto& b : f.buffers) b.data.assign(f.sizeimage, 0);
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= f.buffers.size()) return err(EINVAL);
        b->length = uint32_t(f.buffers[b->index].data.size());
        b->m.offset = b->index * kPage;
        return 0;
      }
      case VIDIOC_QBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= f.buffers.size() || f.buffers[b->index].queued) return err(EINVAL);
        f.buffers[b->index].queued = true;
        f.queue.push_back(b->index);
        if (depth) log_.push_back(hida::strprintf("QBUF %u", b->index));
        return 0;
      }
      case VIDIOC_DQBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (!f.streaming) return err(EINVAL);
        if (!depth || script_.empty() || f.queue.empty()) return err(EAGAIN);
        const Step s = script_.front();
        script_.pop_front();
        if (s == Step::eagain) return err(EAGAIN);
        if (s == Step::enodev) {
          f.dead = true;
          return err(ENODEV);
        }
        const uint32_t i = f.queue.front();
        f.queue.pop_front();
        f.buffers[i].queued = false;
        auto& data = f.buffers[i].data;
        for (int r = 0; r < raw_h(); ++r)
          for (int c = 0; c < raw_w(); ++c) {
            const uint16_t v = raw_value(r, c, sequence_);
            std::memcpy(&data[size_t(r) * f.bytesperline + size_t(c) * 2], &v, 2);
          }
        b->index = i;
        b->bytesused = s == Step::short_frame ? f.sizeimage / 2 : f.sizeimage;
        b->sequence = sequence_++;
        b->timestamp.tv_sec = 100 + b->sequence / 30;
        b->timestamp.tv_usec = (b->sequence % 30) * 33333;
        log_.push_back(hida::strprintf("DQBUF %u", i));
        return 0;
      }
      case VIDIOC_STREAMON:
        if (f.queue.empty()) return err(EINVAL);
        f.streaming = true;
        return 0;
      case VIDIOC_STREAMOFF:
        f.streaming = false;
        for (auto& b : f.buffers) b.queued = false;
        f.queue.clear();
        return 0;
      case UVCIOC_CTRL_QUERY: {
        auto* q = static_cast<uvc_xu_control_query*>(arg);
        if (!depth || q->unit != 3 || q->selector != 1 || q->size != kHwmPacket) return err(EINVAL);
        if (q->query == UVC_SET_CUR) {
          f.request.assign(q->data, q->data + q->size);
          uint32_t op;
          std::memcpy(&op, q->data + 4, 4);
          opcodes_.push_back(op);
          requests_[op] = f.request;
          return 0;
        }
        if (q->query == UVC_GET_CUR) {
          uint32_t op;
          std::memcpy(&op, f.request.data() + 4, 4);
          const auto r = hwm(op, f.request);
          std::memcpy(q->data, r.data(), std::min<size_t>(r.size(), q->size));
          return 0;
        }
        return err(EINVAL);
      }
      default: return err(ENOTTY);
    }
  }

 private:
  static constexpr size_t kPage = 4096;
  struct Buffer {
    std::vector<uint8_t> data;
    bool queued = false;
  };
  struct Fd {
    std::string path;
    std::vector<Buffer> buffers;
    std::deque<uint32_t> queue;
    uint32_t bytesperline = 0, sizeimage = 0;
    bool streaming = false, dead = false;
    std::vector<uint8_t> request;
  };
  static int err(int e) {
    errno = e;
    return -1;
  }
  bool known_node(const std::string& p) const {
    return p == "/dev/video0" || p == "/dev/video1" || p == "/dev/video2" ||
           (with_imu && (p == "/dev/iio:device0" || p == "/dev/iio:device1"));
  }
  static std::vector<uint8_t> record(int64_t t_ns, int16_t x) {
    std::vector<uint8_t> r(24, 0);
    const int32_t v[3] = {x, int32_t(2 * x), int32_t(3 * x)};
    std::memcpy(r.data(), v, 12);
    std::memcpy(r.data() + 16, &t_ns, 8);
    return r;
  }

  mutable std::mutex m_;
  std::map<int, Fd> fds_;
  int next_fd_ = 100;
  std::set<void*> maps_;
  std::deque<Step> script_;
  bool unplugged_ = false;
  uint32_t sequence_ = 0;
  std::vector<std::string> log_;
  std::vector<uint32_t> opcodes_;
  std::map<uint32_t, std::vector<uint8_t>> requests_;
  std::map<std::string, std::string> written_;
  std::deque<std::vector<uint8_t>> imu_records_[2];
};

}  // namespace hida::sensor::test
