#include "v4l2.hpp"

#include <numbers>
#include <dirent.h>
#include <fcntl.h>
#include <linux/usb/video.h>
#include <linux/uvcvideo.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "hida/core/error.hpp"
#include "hida/core/log.hpp"
#include "iio.hpp"

namespace hida::sensor {

// ---------------------------------------------------------------------------------------------
// The real system calls.

namespace {

class RealSys final : public Sys {
 public:
  int open(const std::string& path, int flags) override {
    return ::open(path.c_str(), flags | O_CLOEXEC);
  }
  int close(int fd) override { return ::close(fd); }
  int ioctl(int fd, unsigned long request, void* arg) override {
    int r;
    do r = ::ioctl(fd, request, arg);
    while (r < 0 && errno == EINTR);
    return r;
  }
  void* mmap(size_t length, int fd, off_t offset) override {
    return ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, offset);
  }
  int munmap(void* addr, size_t length) override { return ::munmap(addr, length); }
  int poll(int fd, int timeout_ms, short& revents) override {
    pollfd p{fd, POLLIN | POLLPRI, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    revents = p.revents;
    return r;
  }
  ssize_t read(int fd, void* buf, size_t n) override { return ::read(fd, buf, n); }
  bool read_file(const std::string& path, std::string& out) override {
    std::ifstream in(path);
    if (!in) return false;
    std::ostringstream s;
    s << in.rdbuf();
    out = s.str();
    while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
    return true;
  }
  bool write_file(const std::string& path, const std::string& value) override {
    std::ofstream out(path);
    out << value;
    out.flush();
    return bool(out);
  }
  std::vector<std::string> list_dir(const std::string& path) override {
    std::vector<std::string> names;
    if (DIR* d = ::opendir(path.c_str())) {
      while (dirent* e = ::readdir(d))
        if (e->d_name[0] != '.') names.emplace_back(e->d_name);
      ::closedir(d);
    }
    return names;
  }
};

}  // namespace

Sys& real_sys() {
  static RealSys sys;
  return sys;
}

// ---------------------------------------------------------------------------------------------
// Discovery.

std::optional<CameraFamily> camera_family(uint16_t pid) {
  switch (pid) {
    case 0x0B64:
    case 0x0B3D:
    case 0x0B0D:
    case 0x0B68:  // L515, L515 pre-PRQ, L500, L535
      return CameraFamily::l500;
    case 0x0AD3:
    case 0x0AD4:
    case 0x0AD6:
    case 0x0B07:
    case 0x0B3A:
    case 0x0B5C:
    case 0x0B5B:
    case 0x0B4B:
    case 0x0B6B:  // D415, D430, D4xx USB2, D435, D435i, D455, D405, D430i, D421
      return CameraFamily::d400;
    default: return std::nullopt;
  }
}

const char* camera_model(uint16_t pid) {
  switch (pid) {
    case 0x0B64: return "L515";
    case 0x0B3D: return "L515 (pre-production)";
    case 0x0B0D: return "L500";
    case 0x0B68: return "L535";
    case 0x0AD3: return "D415";
    case 0x0AD4: return "D430";
    case 0x0AD6: return "D4xx (USB 2)";
    case 0x0B07: return "D435";
    case 0x0B3A: return "D435i";
    case 0x0B5C: return "D455";
    case 0x0B5B: return "D405";
    case 0x0B4B: return "D430i";
    case 0x0B6B: return "D421";
    default: return "unknown";
  }
}

namespace {

int video_index(const std::string& name) {
  if (name.rfind("video", 0) != 0 || name.size() == 5) return -1;
  for (size_t i = 5; i < name.size(); ++i)
    if (name[i] < '0' || name[i] > '9') return -1;
  return std::stoi(name.substr(5));
}

// What a node is: the fourccs of a capture node, or a UVC metadata node (per-frame timestamps and
// exposure, which HIDA lists but does not read). Neither for nodes that do not open.
struct NodeKind {
  std::vector<uint32_t> formats;
  bool metadata = false;
};
NodeKind probe_node(Sys& sys, const std::string& dev) {
  NodeKind out;
  const int fd = sys.open(dev, O_RDWR | O_NONBLOCK);
  if (fd < 0) return out;
  v4l2_capability cap{};
  if (sys.ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0) {
    const uint32_t caps =
        (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    out.metadata = (caps & V4L2_CAP_META_CAPTURE) != 0;
    if ((caps & V4L2_CAP_VIDEO_CAPTURE) && !out.metadata) {
      for (uint32_t i = 0; i < 64; ++i) {
        v4l2_fmtdesc d{};
        d.index = i;
        d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (sys.ioctl(fd, VIDIOC_ENUM_FMT, &d) != 0) break;
        out.formats.push_back(d.pixelformat);
      }
    }
  }
  sys.close(fd);
  return out;
}

}  // namespace

namespace {
const std::string kVideoRoot = "/sys/class/video4linux/";
}  // namespace

std::vector<CameraNodes> find_cameras(Sys& sys) {
  const std::string& root = kVideoRoot;
  std::vector<std::pair<int, std::string>> nodes;
  for (const std::string& n : sys.list_dir(root))
    if (int i = video_index(n); i >= 0) nodes.emplace_back(i, n);
  std::sort(nodes.begin(), nodes.end());  // numerically, as LRS does

  std::vector<CameraNodes> found;
  for (const auto& [index, name] : nodes) {
    std::string modalias, bus, devpath;
    if (!sys.read_file(root + name + "/device/modalias", modalias)) continue;
    unsigned vid = 0, pid = 0;
    if (std::sscanf(modalias.c_str(), "usb:v%4Xp%4X", &vid, &pid) != 2 || vid != 0x8086) continue;
    const auto family = camera_family(uint16_t(pid));
    if (!family) continue;
    sys.read_file(root + name + "/device/../busnum", bus);
    sys.read_file(root + name + "/device/../devpath", devpath);
    const std::string usb = bus + "-" + devpath;
    auto it = std::find_if(found.begin(), found.end(),
                           [&](const CameraNodes& c) { return c.usb == usb; });
    if (it == found.end()) {
      CameraNodes c;
      c.family = *family;
      c.pid = uint16_t(pid);
      c.usb = usb;
      sys.read_file(root + name + "/device/../serial", c.serial);
      sys.read_file(root + name + "/device/../speed", c.usb_speed);
      found.push_back(c);
      it = found.end() - 1;
    }
    const std::string dev = "/dev/" + name;
    const NodeKind kind = probe_node(sys, dev);
    if (kind.metadata) it->metadata.push_back(dev);
    for (uint32_t f : kind.formats) {
      if (f == V4L2_PIX_FMT_Z16 && it->depth.empty()) it->depth = dev;
      if (f == V4L2_PIX_FMT_GREY && it->ir.empty() && it->depth != dev) it->ir = dev;
    }
  }
  found.erase(std::remove_if(found.begin(), found.end(),
                             [](const CameraNodes& c) { return c.depth.empty(); }),
              found.end());
  std::stable_sort(found.begin(), found.end(), [](const CameraNodes& a, const CameraNodes& b) {
    return a.family == CameraFamily::l500 && b.family != CameraFamily::l500;
  });
  for (CameraNodes& c : found) {
    find_iio_imu(sys, c);
    for (std::string* s : {&c.serial, &c.usb_speed})  // sysfs attributes end in a newline
      while (!s->empty() && std::isspace(static_cast<unsigned char>(s->back()))) s->pop_back();
  }
  return found;
}

CameraNodes find_camera(Sys& sys, const std::string& which) {
  auto want = [&](const CameraNodes& c) {
    if (which == "l515") return c.family == CameraFamily::l500;
    if (which == "d400") return c.family == CameraFamily::d400;
    return true;
  };
  for (const CameraNodes& c : find_cameras(sys))
    if (want(c)) return c;
  fail("no RealSense camera found (%s): no Intel L5xx/D4xx video node with a Z16 format under %s",
       which.c_str(), kVideoRoot.c_str());
}

void remap_portrait(const uint16_t* raw, size_t stride, int W, int H, uint16_t* out) {
  // output(y, x) = raw(W-1-x, H-1-y), in 32x32 tiles so both sides stay in cache.
  constexpr int T = 32;
  for (int y0 = 0; y0 < H; y0 += T)
    for (int x0 = 0; x0 < W; x0 += T)
      for (int y = y0; y < std::min(H, y0 + T); ++y) {
        uint16_t* o = out + size_t(y) * W;
        const int col = H - 1 - y;
        for (int x = x0; x < std::min(W, x0 + T); ++x) o[x] = raw[size_t(W - 1 - x) * stride + col];
      }
}

// ---------------------------------------------------------------------------------------------
// Streaming.

namespace {

struct LiveFault {
  std::string what;
};

const char* errno_fault(int e) {
  return (e == ENODEV || e == EIO || e == ENXIO || e == ESHUTDOWN) ? "camera unplugged" : nullptr;
}

// One streaming pin (depth or IR): format, mmap'd buffers, dequeue/requeue. Releases everything
// it acquired in its destructor, in reverse order.
class Pin {
 public:
  Pin(Sys& sys, const std::string& dev, uint32_t pixfmt, int raw_w, int raw_h, int fps, int buffers)
      : sys_(sys), dev_(dev) {
    fd_ = sys_.open(dev, O_RDWR | O_NONBLOCK);
    if (fd_ < 0) {
      const int e = errno;
      fail("%s: %s (%s)", dev.c_str(), errno_fault(e) ? errno_fault(e) : "cannot open",
           std::strerror(e));
    }
    try {
      start(pixfmt, raw_w, raw_h, fps, buffers);
    } catch (...) {
      release();
      throw;
    }
  }
  ~Pin() { release(); }
  Pin(const Pin&) = delete;
  Pin& operator=(const Pin&) = delete;

  int fd() const { return fd_; }
  const v4l2_pix_format& format() const { return fmt_; }

  // Dequeues one filled buffer: false on EAGAIN; throws LiveFault on device loss.
  bool dequeue(v4l2_buffer& b) {
    b = {};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (sys_.ioctl(fd_, VIDIOC_DQBUF, &b) == 0) {
      if (b.index >= maps_.size())
        throw LiveFault{dev_ + ": driver returned buffer index out of range"};
      return true;
    }
    const int e = errno;
    if (e == EAGAIN) return false;
    throw LiveFault{errno_fault(e) ? std::string(errno_fault(e))
                                   : dev_ + ": VIDIOC_DQBUF: " + std::strerror(e)};
  }
  void requeue(const v4l2_buffer& b) {
    v4l2_buffer q = b;
    if (sys_.ioctl(fd_, VIDIOC_QBUF, &q) != 0) {
      const int e = errno;
      throw LiveFault{errno_fault(e) ? std::string(errno_fault(e))
                                     : dev_ + ": VIDIOC_QBUF: " + std::strerror(e)};
    }
  }
  const uint8_t* data(const v4l2_buffer& b) const {
    return static_cast<const uint8_t*>(maps_[b.index].first);
  }
  size_t length(const v4l2_buffer& b) const { return maps_[b.index].second; }
  // Returns every filled buffer to the driver (for a pin nobody reads, like IR).
  void drain() {
    v4l2_buffer b;
    while (dequeue(b)) requeue(b);
  }

 private:
  void check(int r, const char* what) {
    if (r == 0) return;
    const int e = errno;
    if (errno_fault(e)) fail("%s: camera unplugged (%s: %s)", dev_.c_str(), what, std::strerror(e));
    fail("%s: %s failed: %s", dev_.c_str(), what, std::strerror(e));
  }

  void start(uint32_t pixfmt, int w, int h, int fps, int buffers) {
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.pixelformat = pixfmt;
    f.fmt.pix.width = uint32_t(w);
    f.fmt.pix.height = uint32_t(h);
    f.fmt.pix.field = V4L2_FIELD_NONE;
    if (sys_.ioctl(fd_, VIDIOC_S_FMT, &f) != 0) {
      const int e = errno;
      if (errno_fault(e)) fail("%s: camera unplugged (VIDIOC_S_FMT)", dev_.c_str());
      fail("%s: format refused: %.4s %dx%d (%s)", dev_.c_str(),
           reinterpret_cast<const char*>(&pixfmt), w, h, std::strerror(e));
    }
    // S_FMT may adjust instead of failing: anything but exactly what we asked for is a refusal.
    if (f.fmt.pix.pixelformat != pixfmt || int(f.fmt.pix.width) != w || int(f.fmt.pix.height) != h)
      fail("%s: format refused: asked %.4s %dx%d, camera offers %.4s %ux%u", dev_.c_str(),
           reinterpret_cast<const char*>(&pixfmt), w, h,
           reinterpret_cast<const char*>(&f.fmt.pix.pixelformat), f.fmt.pix.width,
           f.fmt.pix.height);
    fmt_ = f.fmt.pix;
    if (fmt_.bytesperline == 0)
      fmt_.bytesperline = uint32_t(w) * (pixfmt == V4L2_PIX_FMT_Z16 ? 2 : 1);
    if (fmt_.sizeimage == 0) fmt_.sizeimage = fmt_.bytesperline * uint32_t(h);

    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    parm.parm.capture.timeperframe.numerator = 1;
    parm.parm.capture.timeperframe.denominator = uint32_t(fps);
    if (sys_.ioctl(fd_, VIDIOC_S_PARM, &parm) != 0 && errno_fault(errno))
      fail("%s: camera unplugged (VIDIOC_S_PARM)", dev_.c_str());

    v4l2_requestbuffers req{};
    req.count = uint32_t(buffers);
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    check(sys_.ioctl(fd_, VIDIOC_REQBUFS, &req), "VIDIOC_REQBUFS");
    if (req.count < 2)
      fail("%s: driver granted %u buffers, need at least 2", dev_.c_str(), req.count);
    requested_ = true;
    for (uint32_t i = 0; i < req.count; ++i) {
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      b.index = i;
      check(sys_.ioctl(fd_, VIDIOC_QUERYBUF, &b), "VIDIOC_QUERYBUF");
      void* p = sys_.mmap(b.length, fd_, off_t(b.m.offset));
      if (p == MAP_FAILED)
        fail("%s: mmap of buffer %u failed: %s", dev_.c_str(), i, std::strerror(errno));
      maps_.emplace_back(p, b.length);
      check(sys_.ioctl(fd_, VIDIOC_QBUF, &b), "VIDIOC_QBUF");
    }
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    check(sys_.ioctl(fd_, VIDIOC_STREAMON, &type), "VIDIOC_STREAMON");
    streaming_ = true;
  }

  void release() {
    if (fd_ < 0) return;
    if (streaming_) {
      int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      sys_.ioctl(fd_, VIDIOC_STREAMOFF, &type);  // fails harmlessly on an unplugged camera
    }
    for (auto& [p, n] : maps_) sys_.munmap(p, n);
    maps_.clear();
    if (requested_) {
      v4l2_requestbuffers req{};
      req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      req.memory = V4L2_MEMORY_MMAP;
      sys_.ioctl(fd_, VIDIOC_REQBUFS, &req);
    }
    sys_.close(fd_);
    fd_ = -1;
  }

  Sys& sys_;
  std::string dev_;
  int fd_ = -1;
  v4l2_pix_format fmt_{};
  std::vector<std::pair<void*, size_t>> maps_;
  bool requested_ = false, streaming_ = false;
};

// HWM over the depth node's extension unit. EIO/EAGAIN/EBUSY are retried (LRS retries XU
// access 100 x 10 ms; a belt unit must not hang that long, so a few tries here).
std::vector<uint8_t> hwm_transfer(Sys& sys, int fd, const std::string& dev,
                                  const std::vector<uint8_t>& request, uint32_t opcode) {
  std::vector<uint8_t> reply(kHwmPacket, 0);
  for (uint8_t query : {uint8_t(UVC_SET_CUR), uint8_t(UVC_GET_CUR)}) {
    std::vector<uint8_t> buf = query == UVC_SET_CUR ? request : reply;
    uvc_xu_control_query q{};
    q.unit = 3;
    q.selector = 1;
    q.query = query;
    q.size = uint16_t(kHwmPacket);
    q.data = buf.data();
    int tries = 0;
    while (sys.ioctl(fd, UVCIOC_CTRL_QUERY, &q) != 0) {
      const int e = errno;
      if (errno_fault(e)) fail("%s: camera unplugged (HWM 0x%X)", dev.c_str(), opcode);
      if ((e != EIO && e != EAGAIN && e != EBUSY) || ++tries >= 5)
        fail("%s: HWM command 0x%X: %s failed: %s", dev.c_str(), opcode,
             query == UVC_SET_CUR ? "SET_CUR" : "GET_CUR", std::strerror(e));
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (query == UVC_GET_CUR) reply = buf;
  }
  return reply;
}

std::string read_firmware(Sys& sys, int fd, const std::string& dev) {
  return firmware_version(
      hwm_payload(hwm_transfer(sys, fd, dev, hwm_request(kHwmGvd), kHwmGvd), kHwmGvd));
}

// L515 firmware bug RS5-5453: consecutive depth start/stop actions need >= 2 s between them
// (LRS's action_delayer). One clock for the process: there is one camera.
void wait_for_action_gap(std::chrono::milliseconds gap) {
  static std::mutex m;
  static std::chrono::steady_clock::time_point last{};
  std::lock_guard lock(m);
  const auto due = last + gap;
  if (std::chrono::steady_clock::now() < due) std::this_thread::sleep_until(due);
  last = std::chrono::steady_clock::now();
}

class LiveCamera final : public FrameSource {
 public:
  LiveCamera(Sys& sys, const CameraNodes& nodes, const LiveOptions& opt)
      : sys_(sys), nodes_(nodes), opt_(opt) {
    const bool l500 = nodes.family == CameraFamily::l500;
    // L515 depth pins are portrait: ask for H wide x W tall.
    const int raw_w = l500 ? opt.height : opt.width, raw_h = l500 ? opt.width : opt.height;
    if (l500) wait_for_action_gap(opt.action_gap);
    depth_ = std::make_unique<Pin>(sys, nodes.depth, V4L2_PIX_FMT_Z16, raw_w, raw_h, opt.fps,
                                   opt.buffers);
    if (l500) {
      configure_l500();
      // LRS always streams IR with depth (the FW's depth improves with it); we drain and drop it.
      if (!nodes.ir.empty())
        ir_ = std::make_unique<Pin>(sys, nodes.ir, V4L2_PIX_FMT_GREY, raw_w, raw_h, opt.fps,
                                    opt.buffers);
    } else {
      configure_d400();
    }
    if (!nodes.accel.empty() && !nodes.gyro.empty()) {
      try {
        imu_ = std::make_unique<IioImu>(sys, nodes.accel, nodes.gyro);
      } catch (const Error& e) { log::warn("IMU unavailable: %s", e.what()); }
    }
    info_.kind = l500 ? "l515" : "d400";
    info_.frame_count = -1;
    info_.fps = opt.fps;
    info_.intrinsics = k_;
    info_.depth_unit = unit_;
    info_.has_imu = imu_ != nullptr;
    info_.usb_port = nodes.usb;
    info_.streams.push_back(strprintf("depth %s %dx%d z16 @ %d Hz%s, USB %04x:%04x at %s",
                                      nodes.depth.c_str(), opt.width, opt.height, opt.fps,
                                      l500 ? " (portrait raw, re-mapped)" : "", 0x8086, nodes.pid,
                                      nodes.usb.c_str()));
    if (ir_) info_.streams.push_back("ir " + nodes.ir + " (streamed with depth, not delivered)");
    if (imu_) info_.streams.push_back("imu " + nodes.accel + " + " + nodes.gyro);
  }

  SourceInfo info() const override { return info_; }
  std::string last_fault() const override { return fault_; }

  ReadStatus read(DepthFrame& frame, std::vector<ImuSample>& imu,
                  std::chrono::milliseconds timeout) override {
    if (!depth_) return ReadStatus::fault;
    try {
      const auto deadline = std::chrono::steady_clock::now() + timeout;
      for (;;) {
        if (ir_) ir_->drain();
        if (imu_) imu_->read_available(imu);
        v4l2_buffer b;
        if (depth_->dequeue(b)) {
          const bool ok = take(b, frame);
          depth_->requeue(b);
          if (ok) return ReadStatus::frame;
          continue;  // a short payload is a lost frame, not a fault
        }
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0) return ReadStatus::timeout;
        short revents = 0;
        const int r = sys_.poll(depth_->fd(), int(left.count()), revents);
        if (r < 0 && errno != EINTR)
          throw LiveFault{errno_fault(errno) ? "camera unplugged" : "poll failed"};
        if (r > 0 && (revents & (POLLERR | POLLHUP | POLLNVAL)))
          throw LiveFault{"camera unplugged"};
        if (r == 0) return ReadStatus::timeout;
      }
    } catch (const LiveFault& f) {
      fault_ = f.what;
      release();  // unmaps and closes now; the sensor thread reconnects
      return ReadStatus::fault;
    }
  }

  ~LiveCamera() override { release(); }

 private:
  void release() {
    if (depth_ && nodes_.family == CameraFamily::l500) wait_for_action_gap(opt_.action_gap);
    ir_.reset();
    depth_.reset();
    imu_.reset();
  }

  void configure_l500() {
    const int fd = depth_->fd();
    const std::string& dev = nodes_.depth;
    log::info("%s: L515 firmware %s", dev.c_str(), read_firmware(sys_, fd, dev).c_str());
    const auto table =
        hwm_transfer(sys_, fd, dev, hwm_request(kHwmDepthIntrinsics), kHwmDepthIntrinsics);
    const DepthCalibration cal =
        parse_depth_intrinsics(hwm_payload(table, kHwmDepthIntrinsics), opt_.width, opt_.height);
    k_ = cal.intrinsics;
    unit_ = cal.depth_unit;
    if (opt_.disable_free_fall) {
      // A belt-worn camera is jolted by every step: free-fall shutdown would stop the laser.
      const auto r = hwm_transfer(sys_, fd, dev, hwm_request(kHwmFallDetect, 0), kHwmFallDetect);
      hwm_payload(r, kHwmFallDetect);
    }
  }

  // D400 depth units default to 1 mm. The intrinsics are the camera's own, from its coefficients
  // table. A camera that cannot give them (a refused command, a short or corrupt table) still
  // streams, on a nominal D435 depth field of view (87 x 58 degrees) and with a warning: depth
  // keeps coming and the geometry is close, where refusing would leave the wearer with nothing.
  void configure_d400() {
    unit_ = 0.001f;
    const int fd = depth_->fd();
    const std::string& dev = nodes_.depth;
    try {
      log::info("%s: D400 firmware %s", dev.c_str(), read_firmware(sys_, fd, dev).c_str());
      const auto reply =
          hwm_transfer(sys_, fd, dev, hwm_request(kHwmGetCalibrationTable, kD400CoefficientsTable),
                       kHwmGetCalibrationTable);
      const D400Calibration cal = parse_d400_coefficients(
          hwm_payload(reply, kHwmGetCalibrationTable), opt_.width, opt_.height);
      k_ = cal.intrinsics;
      log::info(
          "%s: D400 depth intrinsics from the camera: fx %.3f fy %.3f ppx %.3f ppy %.3f, "
          "baseline %.2f mm",
          dev.c_str(), k_.fx, k_.fy, k_.cx, k_.cy, cal.baseline_mm);
      return;
    } catch (const Error& e) {
      log::warn("%s: D400 intrinsics are nominal (87x58 deg field of view), not calibrated: %s",
                dev.c_str(), e.what());
    }
    k_ = CameraIntrinsics{};
    k_.width = opt_.width;
    k_.height = opt_.height;
    k_.fx = opt_.width / 2.0 / std::tan(87.0 * std::numbers::pi / 360.0);
    k_.fy = opt_.height / 2.0 / std::tan(58.0 * std::numbers::pi / 360.0);
    k_.cx = (opt_.width - 1) / 2.0;
    k_.cy = (opt_.height - 1) / 2.0;
  }

  bool take(const v4l2_buffer& b, DepthFrame& frame) {
    const auto& f = depth_->format();
    const size_t need = size_t(f.bytesperline) * f.height;
    if (b.bytesused < need || depth_->length(b) < need || (b.flags & V4L2_BUF_FLAG_ERROR)) {
      ++short_frames_;
      log::debug("%s: frame %u has %u of %zu bytes; dropped (%llu so far)", nodes_.depth.c_str(),
                 b.sequence, b.bytesused, need, (unsigned long long)short_frames_);
      return false;
    }
    const auto* raw = reinterpret_cast<const uint16_t*>(depth_->data(b));
    frame.width = opt_.width;
    frame.height = opt_.height;
    frame.depth.resize(size_t(opt_.width) * opt_.height);
    if (nodes_.family == CameraFamily::l500) {
      remap_portrait(raw, f.bytesperline / 2, opt_.width, opt_.height, frame.depth.data());
    } else {
      for (int y = 0; y < opt_.height; ++y)
        std::memcpy(frame.depth.data() + size_t(y) * opt_.width,
                    depth_->data(b) + size_t(y) * f.bytesperline, size_t(opt_.width) * 2);
    }
    frame.rgb.clear();
    frame.timestamp_ns =
        int64_t(b.timestamp.tv_sec) * 1000000000 + int64_t(b.timestamp.tv_usec) * 1000;
    frame.sequence = b.sequence;
    frame.depth_unit = unit_;
    frame.intrinsics = k_;
    return true;
  }

  Sys& sys_;
  CameraNodes nodes_;
  LiveOptions opt_;
  std::unique_ptr<Pin> depth_, ir_;
  std::unique_ptr<IioImu> imu_;
  CameraIntrinsics k_;
  float unit_ = 0.00025f;
  SourceInfo info_;
  std::string fault_;
  uint64_t short_frames_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> open_live_camera(Sys& sys, const CameraNodes& nodes,
                                              const LiveOptions& options) {
  return std::make_unique<LiveCamera>(sys, nodes, options);
}

std::string camera_firmware(Sys& sys, const CameraNodes& nodes) {
  const int fd = sys.open(nodes.depth, O_RDWR | O_NONBLOCK);
  if (fd < 0) fail("%s: cannot open: %s", nodes.depth.c_str(), std::strerror(errno));
  try {
    std::string version = read_firmware(sys, fd, nodes.depth);
    sys.close(fd);
    return version;
  } catch (...) {
    sys.close(fd);
    throw;
  }
}

std::unique_ptr<FrameSource> open_camera(const std::string& which, const CameraOptions& camera) {
  LiveOptions options;
  static_cast<CameraOptions&>(options) = camera;
  return open_live_camera(real_sys(), find_camera(real_sys(), which), options);
}

}  // namespace hida::sensor
