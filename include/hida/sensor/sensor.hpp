// The sensor module: every depth source (live RealSense L515 / D400 over V4L2, RealSense .bag,
// TUM RGB-D / simulator folders, ScanNet .sens) behind one FrameSource interface, a fixed-capacity
// single-producer/single-consumer FrameRing between the sensor thread and its consumer, and the
// SensorThread that runs a source, reports faults as events and reconnects with back-off.
// The rest of the process cannot tell live from replay.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "hida/core/settings.hpp"
#include "hida/core/frame.hpp"
#include "hida/core/intrinsics.hpp"

namespace hida::sensor {

struct SourceInfo {
  std::string kind;          // "tum", "bag", "sens", "l515", "d400"
  int64_t frame_count = -1;  // -1 for a live camera
  double fps = 0;
  CameraIntrinsics intrinsics;  // of the depth image as delivered (landscape)
  float depth_unit = 0;         // metres per depth count
  double duration_s = 0;        // 0 for a live camera
  bool has_rgb = false, has_imu = false;
  std::vector<std::string> streams;  // one human-readable line per stream ("depth 640x480 z16 ...")
  std::string
      usb_port;  // live: the camera's USB port, "bus-ports" as the kernel names it ("2-1.3")
};

enum class ReadStatus { frame, timeout, end, fault };
const char* to_string(ReadStatus);

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual SourceInfo info() const = 0;
  // Fills `frame` (reusing its buffers) and appends IMU samples up to the frame's time.
  // Waits at most `timeout` (a paced replay returns `timeout` when its next frame is not due yet).
  virtual ReadStatus read(DepthFrame& frame, std::vector<ImuSample>& imu,
                          std::chrono::milliseconds timeout) = 0;
  // Why the last read returned `fault` ("camera unplugged", "stream stalled", "format refused").
  virtual std::string last_fault() const = 0;
};

// What a live camera is asked for.
struct CameraOptions {
  int width = 640, height = 480, fps = 30;  // L515: 1024x768, 640x480 or 320x240 at 30 Hz
  bool disable_free_fall = true;            // belt-worn: walking jolts must not shut the laser
};

// The sensor section of config/hida.yaml.
struct Settings {
  std::string source = "auto";   // "auto" = first camera found, else a recording path
  CameraOptions camera;          // sensor.width, height, fps, disable_free_fall_detection
  int ring_capacity = 8;         // frames held between sensor and tracking threads
  double stall_timeout_s = 1.0;  // no frame for this long = stalled stream
  double reconnect_max_s = 5.0;  // cap of the reconnect back-off
};
settings::Section settings_section(Settings& s);

// uri: a TUM/sim/ICL folder, a .bag, a .sens, or "live" / "auto" / "l515" / "d400" for a camera.
// `realtime` paces a recording at its own frame rate; otherwise it plays as fast as read.
// Throws hida::Error naming the file (and byte offset) when a recording cannot be opened, and
// "no RealSense camera found" / "format refused: ..." when a camera cannot be brought up.
std::unique_ptr<FrameSource> open_source(const std::string& uri, bool realtime = false,
                                         const CameraOptions& camera = {});
bool is_camera_uri(const std::string& uri);  // "live", "auto", "l515" or "d400"

// What a TUM RGB-D folder says about itself (TumWriter::finish).
struct TumFolderInfo {
  std::string origin;  // provenance: the lists' "# file:" line and intrinsics.json "generator"
  std::string sensor;  // intrinsics.json "sensor" ("simulated Intel RealSense L515", "l515")
  CameraIntrinsics intrinsics;
  double fps = 30;
  int imu_hz = 0;                           // written when there are IMU samples
  double depth_min_m = 0, depth_max_m = 0;  // 0: not written
  std::vector<double> imu_from_camera_m;    // 3 values or empty: not written
};

// Writes a recording as a TUM RGB-D folder, the layout open_source() reads back: depth/<t>.png
// (16-bit, metres x 5000), rgb/<t>.png, depth.txt, rgb.txt, imu.txt (timestamp gx gy gz ax ay
// az) and intrinsics.json, <t> being the frame's time in seconds to the microsecond. Each file is
// written atomically; a full disk is hida::StorageFull naming the file.
class TumWriter {
 public:
  explicit TumWriter(std::string dir);  // creates dir/depth and dir/rgb; throws if not writable
  // One frame's images (rgb/ when it has colour). Safe from several threads for distinct frames.
  void write_frame(const DepthFrame& frame) const;
  // The lists of the frames written (their times, in order), imu.txt and intrinsics.json.
  void finish(const TumFolderInfo& info, const std::vector<int64_t>& frame_times_ns, bool with_rgb,
              const std::vector<ImuSample>& imu) const;
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
};
// "12.345678": a frame time as TUM file names and lists write it.
std::string tum_stamp(int64_t timestamp_ns);

struct RecordStats {
  int64_t frames = 0;   // written
  int64_t dropped = 0;  // live: frames the writer could not keep up with (the ring dropped them)
  int64_t imu = 0;      // IMU samples written
  double seconds = 0;   // of the recording, first to last frame
};
// `hida record`: reads `uri` (a camera, or a recording) through a SensorThread, as hidad does,
// and writes what arrives to `dir` with TumWriter, for `seconds` (<= 0: until a recording ends;
// a camera then needs `stop`). A camera that faults is reconnected as in the daemon. A write
// error (a full disk) ends the recording: the lists of the frames already written are written
// when they still fit, and the error is rethrown, so every frame on disk stays readable.
RecordStats record_to_folder(const std::string& uri, const std::string& dir, double seconds,
                             const CameraOptions& camera = {}, std::stop_token stop = {});
class FrameRing;
// The writing half of record_to_folder, for any producer: pops `ring` into a TumWriter on `dir`
// until the ring is closed and drained, `stop` is asked, `seconds` of frames are in (<= 0: no
// limit) or a write fails, then writes the lists; `info` and `origin` go into intrinsics.json.
// Throws like record_to_folder.
RecordStats record_ring(FrameRing& ring, const std::string& dir, const SourceInfo& info,
                        const std::string& origin, double seconds = 0, std::stop_token stop = {});

// Fixed-capacity SPSC ring of preallocated frames. When the consumer falls behind, the producer
// drops the oldest queued frame and counts it; publish() never blocks and never allocates per
// frame (slots keep their buffers), and a producer that must not drop waits in wait_for_room()
// first. IMU samples travel in their own bounded queue so that a dropped frame does not lose the
// samples the consumer needs to integrate across the gap.
// Lock-free: slot indices move through atomics; the consumer sleeps on a futex with a timeout.
class FrameRing {
 public:
  struct Stats {
    uint64_t published = 0;    // frames handed to the ring
    uint64_t popped = 0;       // frames the consumer received
    uint64_t dropped = 0;      // frames overwritten before the consumer got them
    uint64_t imu_dropped = 0;  // IMU samples refused because the IMU queue was full
  };

  // `width`x`height` (+ rgb) preallocates every slot; a larger frame grows a slot once.
  FrameRing(size_t capacity, int width, int height, bool with_rgb, size_t imu_capacity = 2048);
  FrameRing(const FrameRing&) = delete;
  FrameRing& operator=(const FrameRing&) = delete;

  // --- producer thread ---
  // The frame the producer fills in place; valid until publish().
  DepthFrame& write_slot() { return slots_[write_index_]; }
  void publish();
  void push(const DepthFrame& frame);                 // copies into write_slot(), then publish()
  void push_imu(std::span<const ImuSample> samples);  // before publishing the frame they precede
  void close();  // end of stream: the consumer drains what is queued, then gets `end`
  // Lossless hand-over (a recording replayed as fast as it is tracked): waits until the queue has
  // room for one more frame, so that the next publish() drops nothing. False after `timeout`.
  bool wait_for_room(std::chrono::milliseconds timeout);

  // --- consumer thread ---
  // Copies the oldest queued frame into `out` (reusing out's buffers) and appends every queued
  // IMU sample stamped at or before it. Returns frame, timeout, or end (closed and drained).
  ReadStatus pop(DepthFrame& out, std::vector<ImuSample>& imu, std::chrono::milliseconds timeout);

  Stats stats() const;
  size_t capacity() const { return capacity_; }
  size_t size() const;  // frames queued now (approximate while the other side runs)

 private:
  bool try_take(uint32_t& slot);
  void wake();
  void wake_producer();

  const size_t capacity_;
  std::vector<DepthFrame> slots_;             // capacity + 2: queued + producer's + consumer's
  std::vector<std::atomic<uint32_t>> queue_;  // slot indices, positions head..tail-1 are queued
  std::vector<std::atomic<uint32_t>> free_;   // slots the consumer handed back
  std::atomic<uint64_t> head_{0}, tail_{0};   // queue_ positions (monotonic counters)
  std::atomic<uint64_t> free_head_{0}, free_tail_{0};
  uint32_t write_index_ = 0;  // producer-owned

  std::vector<ImuSample> imu_;  // IMU ring, classic SPSC (full = sample refused)
  std::atomic<uint64_t> imu_head_{0}, imu_tail_{0};

  std::atomic<uint32_t> signal_{0};  // futex word: bumped on every publish / close
  std::atomic<bool> waiting_{false};
  std::atomic<uint32_t> room_signal_{0};  // futex word: bumped on every pop
  std::atomic<bool> producer_waiting_{false};
  std::atomic<bool> closed_{false};
  std::atomic<uint64_t> published_{0}, popped_{0}, dropped_{0}, imu_dropped_{0};
};

struct SensorEvent {
  enum class Kind { fault, reconnected, end };
  Kind kind = Kind::fault;
  // Short enough to speak: "camera unplugged", "stream stalled", "format refused",
  // "camera not found", "camera error", "recording unreadable", "camera reconnected",
  // "end of recording".
  std::string message;
  std::string detail;  // the full error for the log ("/dev/video2: format refused: asked ...")
};

// The fault message of a recording that cannot be read further (its stream then ends).
inline constexpr const char* kRecordingUnreadable = "recording unreadable";

// What the USB bus says about the cameras on it, for a live source's read loop.
class DeviceWatch {
 public:
  virtual ~DeviceWatch() = default;
  // How many times a RealSense camera arrived or left so far.
  virtual uint64_t changes() const = 0;
  // Waits at most `timeout` until changes() differs from `since` (taken before the attempt that
  // failed, so that an arrival in between is not missed); false on timeout or stop.
  virtual bool wait_for_change(std::stop_token& stop, uint64_t since,
                               std::chrono::milliseconds timeout) = 0;
  // Resets the USB device at `usb_port` (SourceInfo::usb_port): a camera that stopped streaming
  // comes back only after its port is reset. False, and logged why, when it cannot.
  virtual bool reset(const std::string& usb_port) = 0;
};

// DeviceWatch over libusb: hot-plug callbacks for Intel's RealSense product ids, handled on a
// thread of its own, and libusb_reset_device. Never throws: where libusb has no hot-plug (no
// usbfs, no permission) wait_for_change() only waits and available() is false.
class UsbWatch final : public DeviceWatch {
 public:
  UsbWatch();
  ~UsbWatch() override;  // deregisters and joins its thread (within 0.2 s)
  bool available() const;
  uint64_t changes() const override;
  bool wait_for_change(std::stop_token& stop, uint64_t since,
                       std::chrono::milliseconds timeout) override;
  bool reset(const std::string& usb_port) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// "2-1.3" -> bus 2, ports {1, 3}; nullopt for anything else.
struct UsbPort {
  int bus = 0;
  std::vector<int> ports;
};
std::optional<UsbPort> parse_usb_port(const std::string& text);

struct SensorThreadOptions {
  size_t ring_capacity = 8;
  int width = 640, height = 480;  // ring preallocation
  bool with_rgb = true;
  std::chrono::milliseconds read_timeout{200};
  // A recording read as fast as it is tracked: wait for room in the ring instead of dropping the
  // oldest frame, so that a replay gives the same scan every time (live cameras always drop).
  bool lossless = false;
  std::chrono::milliseconds stall_timeout{1000};  // live: no frame this long = stalled
  std::chrono::milliseconds reconnect_initial{250};
  std::chrono::milliseconds reconnect_max{5000};  // back-off doubles up to this
  size_t event_capacity = 32;                     // oldest event dropped beyond this
  // Live: reconnects wake on a hot-plug event instead of sleeping out the back-off, and a stalled
  // camera's port is reset before it is reopened. Not owned; null: plain back-off.
  DeviceWatch* devices = nullptr;
};

// How the sensor settings configure the read loop (its ring is preallocated at the camera's size).
SensorThreadOptions thread_options(const Settings& settings);

// Runs the read loop on its own thread: source -> ring. A fault (or a live stall) closes the
// source, queues an event and reopens with exponential back-off; the end of a recording closes
// the ring. Stopping interrupts every wait (std::stop_token), so stop() returns promptly.
class SensorThread {
 public:
  using Opener = std::function<std::unique_ptr<FrameSource>()>;  // may throw hida::Error
  SensorThread(Opener open, SensorThreadOptions options = {});
  ~SensorThread();  // stops and joins
  void start();
  void stop();

  FrameRing& ring() { return ring_; }
  // Next queued event, waiting at most `timeout`.
  std::optional<SensorEvent> next_event(std::chrono::milliseconds timeout);
  uint64_t reconnects() const { return reconnects_.load(); }

 private:
  void run(std::stop_token stop);
  void emit(SensorEvent::Kind kind, std::string message, std::string detail = "");
  bool sleep_for(std::stop_token& stop, std::chrono::milliseconds d);

  Opener open_;
  SensorThreadOptions options_;
  FrameRing ring_;
  std::mutex event_mutex_;
  std::condition_variable_any event_cv_;
  std::deque<SensorEvent> events_;
  std::atomic<uint64_t> reconnects_{0};
  std::jthread thread_;
};

}  // namespace hida::sensor
