// hidad's tracking thread: the sensor thread's frames through the tracker while a scan runs
// (and, between scans, at a lower rate, so that directions follow where the wearer turns), the
// finished map to perception. It owns the sensor and the tracker; everything else sees a
// snapshot.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>

#include "hida/config/config.hpp"
#include "hida/core/heartbeat.hpp"
#include "hida/daemon/daemon.hpp"
#include "hida/sensor/sensor.hpp"
#include "raw_recording.hpp"
#include "scan.hpp"
#include "scan_archive.hpp"

namespace hida::daemon {

enum class ScanCommand { none, start, stop_keep, stop_discard };

class TrackingThread {
 public:
  struct Hooks {
    std::function<Config()> config;                  // the settings in force when a scan starts
    std::function<void(double coverage)> coverage;   // share of the 12 sectors seen; 1 = complete
    std::function<void(const std::string&)> notice;  // camera faults, said by main
    std::function<bool(MapJob&&)> map_done;          // to perception; false: it has no room
    std::function<bool()> perception_busy;
  };
  TrackingThread(const DaemonOptions& options, ScanArchive& archive, Hooks hooks);
  ~TrackingThread();  // stops and joins; a scan still running is saved unsegmented

  void command(ScanCommand c);
  TrackingSnapshot snapshot() const;
  double stalled_s() const { return beat_.age_s(); }

 private:
  void loop(std::stop_token stop);
  void wait_for_command(std::unique_lock<std::mutex>& lock, std::stop_token stop);
  void open_sensor();
  void start_scan();
  void stop_scan(bool keep);  // keep: the map goes to perception
  void pass_on_sensor_events();
  void track(const DepthFrame& frame, const std::vector<ImuSample>& imu);
  void record_raw(const DepthFrame& frame, const std::vector<ImuSample>& imu);
  MapJob finished_job();  // the tracker's map, with the raw recording when there is one

  const DaemonOptions options_;
  ScanArchive& archive_;
  const Hooks hooks_;
  mutable std::mutex mutex_;
  std::condition_variable_any cv_;
  ScanCommand command_ = ScanCommand::none;  // guarded by mutex_
  TrackingSnapshot snapshot_;                // guarded by mutex_
  Heartbeat beat_;
  // Touched by the tracking thread only.
  Config config_;                          // the settings of the scan in progress
  std::unique_ptr<sensor::UsbWatch> usb_;  // live cameras only; declared first: outlives sensor_
  std::unique_ptr<sensor::SensorThread> sensor_;
  std::unique_ptr<tracking::Tracker> tracker_;
  std::unique_ptr<RawRecording> raw_;  // the scan's raw stream, from its first frame
  int raw_recordings_ = 0;             // names each one's staging folder
  bool scanning_ = false;
  int scan_ = 0;            // the number of the last scan started (MapJob::scan)
  int coverage_count_ = 0;  // sectors seen in this scan
  bool was_lost_ = false;
  Clock::time_point fps_window_start_ = Clock::now();
  uint64_t fps_window_frames_ = 0;

  std::jthread thread_;  // last: started once everything above exists
};

}  // namespace hida::daemon
