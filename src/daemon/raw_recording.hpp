// The raw stream of the scan in progress (depth, IMU, intrinsics) as a TUM folder, so that a scan
// that went wrong in the field replays exactly at the desk (`hida replay`, `hida track`,
// `hidad --replay`). Its own thread writes it through a bounded ring at the idle scheduling
// class: a disk or CPU that cannot keep up costs frames of the recording (counted as dropped),
// never time of the tracking thread.
#pragma once

#include <atomic>
#include <optional>
#include <span>
#include <string>
#include <thread>

#include "hida/sensor/sensor.hpp"

namespace hida::daemon {

class RawRecording {
 public:
  // Starts writing into `dir` (created), for frames of `frame`'s size and intrinsics.
  RawRecording(std::string dir, const DepthFrame& frame, double fps);
  ~RawRecording();  // a recording not finished is discarded: its folder is deleted
  RawRecording(const RawRecording&) = delete;
  RawRecording& operator=(const RawRecording&) = delete;

  // From the tracking thread; never blocks. The IMU samples are those up to the frame.
  void add(const DepthFrame& frame, std::span<const ImuSample> imu);
  // Ends the recording promptly: the writer finishes the frame it is on, leaves out those still
  // queued (counted as dropped with the others it could not keep) and writes the lists. Returns
  // the folder, now a complete recording that the caller owns, with what it holds; nullopt
  // (logged, folder deleted) when the writing failed (a full disk) or kept no frame (a CPU that
  // was never idle during the scan).
  struct Done {
    std::string dir;
    sensor::RecordStats stats;
  };
  std::optional<Done> finish();

 private:
  std::string dir_;
  sensor::FrameRing ring_;
  sensor::SourceInfo info_;
  // Written by the writer thread, read after joining it.
  std::optional<sensor::RecordStats> stats_;
  std::string error_;
  int64_t added_ = 0;  // frames given by the tracking thread
  bool owned_by_caller_ = false;
  std::atomic<bool> finishing_{false};  // finish() has begun: the writer drains at normal class
  std::jthread writer_;                 // last: starts once everything above exists
};

}  // namespace hida::daemon
