// Live RealSense L515 / D400 over V4L2 (sensor.md sections 1-5), behind a thin system-call seam
// so the driver runs against a scripted fake device in tests.
//
//   discovery   sysfs /sys/class/video4linux/videoN/device/{modalias,bInterfaceNumber} -> USB id,
//               pins told apart by VIDIOC_ENUM_FMT fourcc (Z16 depth, GREY IR, YUYV colour)
//   streaming   S_FMT by fourcc, S_PARM rate, mmap'd buffers, poll with a timeout, DQBUF/QBUF
//   geometry    L515 raw depth is portrait: output(y, x) = raw(W-1-x, H-1-y) (anti-transpose)
//   HWM         vendor commands over the depth UVC extension unit (unit 3, selector 1):
//               1024-byte SET_CUR then GET_CUR, reply length at byte 1020, opcode echo check
//   IMU         IIO accel_3d / gyro_3d buffers, timestamps on CLOCK_MONOTONIC like V4L2's
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hida/core/intrinsics.hpp"
#include "hida/sensor/sensor.hpp"
#include "hwm.hpp"

namespace hida::sensor {

// Every system call the live driver makes. Failures return -1 and set errno, as the kernel does.
class Sys {
 public:
  virtual ~Sys() = default;
  virtual int open(const std::string& path, int flags) = 0;
  virtual int close(int fd) = 0;
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* mmap(size_t length, int fd,
                     off_t offset) = 0;  // shared read/write; MAP_FAILED on error
  virtual int munmap(void* addr, size_t length) = 0;
  virtual int poll(int fd, int timeout_ms, short& revents) = 0;  // >0 ready, 0 timeout, -1 error
  virtual ssize_t read(int fd, void* buf, size_t n) = 0;
  virtual bool read_file(const std::string& path, std::string& out) = 0;  // sysfs attribute
  virtual bool write_file(const std::string& path, const std::string& value) = 0;
  virtual std::vector<std::string> list_dir(const std::string& path) = 0;  // entry names
};
Sys& real_sys();

enum class CameraFamily { l500, d400 };
std::optional<CameraFamily> camera_family(uint16_t usb_pid);
// "L515", "D435", ... for a RealSense USB product id of camera_family().
const char* camera_model(uint16_t usb_pid);

struct CameraNodes {
  CameraFamily family = CameraFamily::l500;
  uint16_t pid = 0;
  std::string usb;                    // "bus-devpath", to tell two cameras apart
  std::string depth, ir;              // /dev/videoN of the Z16 and GREY pins ("" when absent)
  std::vector<std::string> metadata;  // UVC metadata nodes, listed (HIDA does not read them)
  std::string accel, gyro;            // /sys/bus/iio/devices/iio:deviceN ("" when absent)
  std::string serial;                 // the USB device's serial number ("" when sysfs has none)
  std::string
      usb_speed;  // Mb/s as sysfs says it ("5000": USB 3; "480": USB 2, too slow for depth + colour)
};
// Every connected camera with a depth node, L5xx first, each with its IMU nodes.
std::vector<CameraNodes> find_cameras(Sys& sys);
// `which`: "live"/"auto" (first L5xx, else first D4xx), "l515" or "d400".
// Throws hida::Error("no RealSense camera found ...") when there is none.
CameraNodes find_camera(Sys& sys, const std::string& which);

// The camera's firmware version ("5.13.0.50"), asked over HWM (GVD) on its depth node, which
// may be streaming in another process. Throws hida::Error when the node cannot be opened or the
// camera does not answer.
std::string camera_firmware(Sys& sys, const CameraNodes& nodes);

// Anti-transpose of a portrait raw frame (raw is `height` wide, `width` tall, `raw_stride`
// pixels per row) into a `width`x`height` landscape frame.
void remap_portrait(const uint16_t* raw, size_t raw_stride, int width, int height, uint16_t* out);

struct LiveOptions : CameraOptions {
  int buffers = 4;                             // mmap'd V4L2 buffers per pin
  std::chrono::milliseconds action_gap{2000};  // L515: least time between stream start and stop
};

// Opens and starts streaming; throws hida::Error ("format refused: ...", "camera unplugged")
// when the camera cannot be brought up. Faults during streaming come back as ReadStatus::fault.
std::unique_ptr<FrameSource> open_live_camera(Sys& sys, const CameraNodes& nodes,
                                              const LiveOptions& options);

}  // namespace hida::sensor
