// record_ring(): what a ring delivers, into a TUM folder; record_to_folder(): a camera or
// recording, through the same SensorThread and ring as hidad, into a folder that `hida replay`,
// `hida track` and `hidad --replay` read back.
#include <optional>

#include "hida/core/error.hpp"
#include "hida/core/log.hpp"
#include "hida/sensor/sensor.hpp"

namespace hida::sensor {

RecordStats record_ring(FrameRing& ring, const std::string& dir, const SourceInfo& info,
                        const std::string& origin, double seconds, std::stop_token stop) {
  using namespace std::chrono_literals;
  const TumWriter out(dir);
  RecordStats stats;
  std::vector<int64_t> times;
  std::vector<ImuSample> imu_all, imu;
  bool with_rgb = false;
  std::exception_ptr error;
  DepthFrame frame;
  while (!stop.stop_requested()) {
    imu.clear();  // pop() appends
    const ReadStatus status = ring.pop(frame, imu, 200ms);
    if (status == ReadStatus::end) break;
    imu_all.insert(imu_all.end(), imu.begin(), imu.end());
    if (status != ReadStatus::frame) continue;
    if (seconds > 0 && !times.empty() &&
        double(frame.timestamp_ns - times.front()) * 1e-9 > seconds)
      break;
    try {
      out.write_frame(frame);
    } catch (const std::exception& e) {  // a full disk: keep what is written readable
      log::error("record: %s", e.what());
      error = std::current_exception();
      break;
    }
    times.push_back(frame.timestamp_ns);
    with_rgb = with_rgb || !frame.rgb.empty();
  }
  stats.dropped = int64_t(ring.stats().dropped);

  TumFolderInfo folder;
  folder.origin = origin;
  folder.sensor = info.kind;
  folder.intrinsics = info.intrinsics;
  folder.fps = info.fps;
  if (imu_all.size() >= 2) {
    const double span_s = double(imu_all.back().timestamp_ns - imu_all.front().timestamp_ns) * 1e-9;
    if (span_s > 0) folder.imu_hz = int(std::lround(double(imu_all.size() - 1) / span_s));
  }
  try {
    out.finish(folder, times, with_rgb, imu_all);
  } catch (const std::exception& e) {
    log::error("record: %s", e.what());
    if (!error) error = std::current_exception();
  }
  if (error) std::rethrow_exception(error);
  stats.frames = int64_t(times.size());
  stats.imu = int64_t(imu_all.size());
  if (times.size() >= 2) stats.seconds = double(times.back() - times.front()) * 1e-9;
  return stats;
}

RecordStats record_to_folder(const std::string& uri, const std::string& dir, double seconds,
                             const CameraOptions& camera, std::stop_token stop) {
  // Opened here first: a camera that is not there, or a recording that cannot be read, is an
  // error before any file is written, and its intrinsics size the ring.
  std::unique_ptr<FrameSource> first = open_source(uri, false, camera);
  const SourceInfo info = first->info();
  const bool live = info.frame_count < 0;
  if (live && seconds <= 0) fail("record %s: a camera needs a duration", uri.c_str());

  SensorThreadOptions options;
  options.width = info.intrinsics.width;
  options.height = info.intrinsics.height;
  options.with_rgb = info.has_rgb;
  options.lossless = !live;  // a recording is copied whole; a camera drops what is not kept up with
  std::optional<UsbWatch> usb;
  if (live) options.devices = &usb.emplace();
  SensorThread thread(
      [&]() -> std::unique_ptr<FrameSource> {
        if (first) return std::move(first);
        return open_source(uri, false, camera);  // reconnect after a camera fault
      },
      options);
  thread.start();
  return record_ring(thread.ring(), dir, info, "hida record " + uri, seconds, stop);
}

}  // namespace hida::sensor
