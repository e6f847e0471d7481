// SensorThread: the read loop between a FrameSource and the FrameRing.
#include <cmath>

#include "hida/core/error.hpp"
#include "hida/core/log.hpp"
#include "hida/sensor/sensor.hpp"

namespace hida::sensor {

settings::Section settings_section(Settings& s) {
  using namespace settings;
  return {"sensor",
          {{"source", s.source, Choices{}},
           {"width", s.camera.width, IntRange{16, 4096}},
           {"height", s.camera.height, IntRange{16, 4096}},
           {"fps", s.camera.fps, IntRange{1, 120}},
           {"ring_capacity", s.ring_capacity, IntRange{2, 256}},
           {"stall_timeout_s", s.stall_timeout_s, RealRange{0.05, 60}},
           {"reconnect_max_s", s.reconnect_max_s, RealRange{0.1, 600}},
           {"disable_free_fall_detection", s.camera.disable_free_fall}}};
}

SensorThreadOptions thread_options(const Settings& c) {
  SensorThreadOptions o;
  o.ring_capacity = size_t(std::max(1, c.ring_capacity));
  o.width = c.camera.width;
  o.height = c.camera.height;
  o.stall_timeout = std::chrono::milliseconds(std::llround(c.stall_timeout_s * 1000));
  o.reconnect_max = std::chrono::milliseconds(std::llround(c.reconnect_max_s * 1000));
  return o;
}

SensorThread::SensorThread(Opener open, SensorThreadOptions options)
    : open_(std::move(open)),
      options_(options),
      ring_(options.ring_capacity, options.width, options.height, options.with_rgb) {}

SensorThread::~SensorThread() { stop(); }

void SensorThread::start() {
  if (thread_.joinable()) return;
  thread_ = std::jthread([this](std::stop_token st) { run(st); });
}

void SensorThread::stop() {
  if (!thread_.joinable()) return;
  thread_.request_stop();
  event_cv_.notify_all();
  thread_.join();
}

void SensorThread::emit(SensorEvent::Kind kind, std::string message, std::string detail) {
  if (detail.empty()) detail = message;
  {
    std::lock_guard lock(event_mutex_);
    if (events_.size() >= options_.event_capacity) events_.pop_front();
    events_.push_back({kind, std::move(message), std::move(detail)});
  }
  event_cv_.notify_all();
}

namespace {

// The speakable gist of a driver error (the drivers put these phrases in their messages).
std::string gist(const std::string& what) {
  for (const char* phrase : {"camera unplugged", "stream stalled", "format refused"})
    if (what.find(phrase) != std::string::npos) return phrase;
  if (what.find("no RealSense camera found") != std::string::npos) return "camera not found";
  return "camera error";
}

}  // namespace

std::optional<SensorEvent> SensorThread::next_event(std::chrono::milliseconds timeout) {
  std::unique_lock lock(event_mutex_);
  if (!event_cv_.wait_for(lock, timeout, [&] { return !events_.empty(); })) return std::nullopt;
  SensorEvent e = std::move(events_.front());
  events_.pop_front();
  return e;
}

// Sleeps `d` unless a stop is requested first; returns false when stopping.
bool SensorThread::sleep_for(std::stop_token& stop, std::chrono::milliseconds d) {
  std::mutex m;
  std::condition_variable_any cv;
  std::unique_lock lock(m);
  cv.wait_for(lock, stop, d, [] { return false; });
  return !stop.stop_requested();
}

void SensorThread::run(std::stop_token stop) {
  std::unique_ptr<FrameSource> source;
  std::vector<ImuSample> imu;
  imu.reserve(512);
  auto backoff = options_.reconnect_initial;
  bool had_source = false, live = false;
  auto last_frame = std::chrono::steady_clock::now();

  // Cameras arriving or leaving, as counted before the last open or drop.
  uint64_t device_changes = options_.devices ? options_.devices->changes() : 0;
  // Waits out the back-off, or less when a camera arrived or left since; false when stopping.
  auto back_off = [&] {
    if (options_.devices) options_.devices->wait_for_change(stop, device_changes, backoff);
    else sleep_for(stop, backoff);
    backoff = std::min(backoff * 2, options_.reconnect_max);
    return !stop.stop_requested();
  };
  // Closes the source, reports why, and backs off; false when stopping. A stalled live camera's
  // USB port is reset once the source is closed (the device re-enumerates and is reopened).
  auto drop_source = [&](std::string why, bool reset_port = false) {
    if (options_.devices) device_changes = options_.devices->changes();
    log::warn("sensor: %s", why.c_str());
    emit(SensorEvent::Kind::fault, gist(why), why);
    const std::string port = source ? source->info().usb_port : "";
    source.reset();
    if (reset_port && options_.devices && !port.empty() && options_.devices->reset(port))
      log::notice("sensor: USB port %s reset", port.c_str());
    return back_off();
  };

  while (!stop.stop_requested()) {
    if (!source) {
      if (options_.devices) device_changes = options_.devices->changes();
      try {
        source = open_();
      } catch (const std::exception& e) {  // hida::Error, and a folder it may not read
        if (!had_source) {
          log::warn("sensor: %s", e.what());
          emit(SensorEvent::Kind::fault, gist(e.what()), e.what());
        }
        had_source = true;  // one "not found" event, then retry quietly
        if (!back_off()) break;
        continue;
      }
      if (had_source) {
        reconnects_.fetch_add(1);
        emit(SensorEvent::Kind::reconnected, "camera reconnected");
      }
      had_source = true;
      live = source->info().frame_count < 0;
      last_frame = std::chrono::steady_clock::now();
    }
    // A lossless replay waits for the tracker instead of dropping a frame; `continue` re-checks
    // the stop token while the tracker takes none (between scans).
    if (options_.lossless && !live && !ring_.wait_for_room(options_.read_timeout)) continue;
    imu.clear();
    ReadStatus status;
    try {
      status = source->read(ring_.write_slot(), imu, options_.read_timeout);
    } catch (const std::exception& e) {
      // A recording that cannot be read further (damaged, shrunk, unreadable; hida::Error,
      // std::filesystem_error or bad_alloc alike): report it and end the stream. Nothing may
      // escape this thread: the daemon and its scan in progress outlive any recording.
      log::error("sensor: %s", e.what());
      emit(SensorEvent::Kind::fault, kRecordingUnreadable, e.what());
      status = ReadStatus::end;
    }
    switch (status) {
      case ReadStatus::frame:
        ring_.push_imu(imu);
        ring_.publish();
        last_frame = std::chrono::steady_clock::now();
        backoff = options_.reconnect_initial;  // healthy again
        break;
      case ReadStatus::timeout:
        if (!imu.empty()) ring_.push_imu(imu);
        if (live && std::chrono::steady_clock::now() - last_frame > options_.stall_timeout)
          drop_source("stream stalled", true);
        break;
      case ReadStatus::fault: drop_source(source->last_fault()); break;
      case ReadStatus::end:
        ring_.close();
        emit(SensorEvent::Kind::end, "end of recording");
        return;
    }
  }
  ring_.close();
}

}  // namespace hida::sensor
