#include "raw_recording.hpp"

#include <pthread.h>
#include <sched.h>

#include <filesystem>

#include "hida/core/log.hpp"

namespace hida::daemon {

namespace {
constexpr size_t kQueuedFrames = 8;  // about 0.3 s at 30 Hz: a write hiccup, not a slow disk

sensor::SourceInfo source_info(const DepthFrame& frame, double fps) {
  sensor::SourceInfo info;
  info.kind = "hidad scan";
  info.fps = fps;
  info.intrinsics = frame.intrinsics;
  info.depth_unit = frame.depth_unit;
  return info;
}
}  // namespace

RawRecording::RawRecording(std::string dir, const DepthFrame& frame, double fps)
    : dir_(std::move(dir)),
      ring_(kQueuedFrames, frame.width, frame.height, !frame.rgb.empty()),
      info_(source_info(frame, fps)),
      writer_([this](std::stop_token stop) {
        // The recording yields to every other thread (SCHED_IDLE, not a real-time policy): on a
        // saturated CPU it is the recording that drops frames, and tracking never waits for it.
        // finish() may have come first and asked for the normal class already.
        const sched_param idle{};
        pthread_setschedparam(pthread_self(), SCHED_IDLE, &idle);
        if (finishing_) pthread_setschedparam(pthread_self(), SCHED_OTHER, &idle);
        try {
          stats_ =
              sensor::record_ring(ring_, dir_, info_, "hidad, the raw stream of a scan", 0, stop);
        } catch (const std::exception& e) { error_ = e.what(); }
      }) {}

RawRecording::~RawRecording() {
  writer_.request_stop();
  ring_.close();
  if (writer_.joinable()) writer_.join();
  if (!owned_by_caller_) {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
}

void RawRecording::add(const DepthFrame& frame, std::span<const ImuSample> imu) {
  ++added_;
  ring_.push_imu(imu);
  ring_.push(frame);
}

std::optional<RawRecording::Done> RawRecording::finish() {
  // The scan is over and the wearer waits for its result: the writer ends with the frame it is
  // writing (the frames still queued, the last ~0.3 s, are left out) and writes the lists, at
  // the normal class rather than when the CPU happens to be idle.
  finishing_ = true;
  const sched_param normal{};
  pthread_setschedparam(writer_.native_handle(), SCHED_OTHER, &normal);
  writer_.request_stop();
  ring_.close();
  writer_.join();
  if (!stats_) {
    log::error("scan: raw recording not kept: %s", error_.c_str());
    return std::nullopt;
  }
  if (stats_->frames == 0) {  // the CPU was never idle during the scan
    log::notice("scan: raw recording not kept: none of its %lld frames was written",
                (long long)added_);
    return std::nullopt;
  }
  owned_by_caller_ = true;
  Done done{dir_, *stats_};
  done.stats.dropped = added_ - done.stats.frames;  // given and not kept, however it was lost
  return done;
}

}  // namespace hida::daemon
