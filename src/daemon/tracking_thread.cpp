#include "tracking_thread.hpp"

#include <utility>

#include "hida/core/log.hpp"
#include "hida/sensor/sensor.hpp"

namespace hida::daemon {

using namespace std::chrono_literals;

namespace {

MapJob map_job(const tracking::Tracker& tracker) {
  MapJob job;
  job.map = tracker.map();
  job.gravity_aligned = tracker.gravity_aligned();
  job.trajectory = tracker.trajectory();
  job.scan_origin = job.trajectory.empty() ? Eigen::Vector3d::Zero()
                                           : Eigen::Vector3d(job.trajectory.front().world_from_sensor.translation());
  job.scan_end = Clock::now();
  return job;
}

}  // namespace

TrackingThread::TrackingThread(const DaemonOptions& options, ScanArchive& archive, Hooks hooks)
    : options_(options), archive_(archive), hooks_(std::move(hooks)),
      thread_([this](std::stop_token s) { loop(s); }) {}

TrackingThread::~TrackingThread() {
  thread_.request_stop();
  cv_.notify_all();
}

void TrackingThread::command(ScanCommand c) {
  std::lock_guard lock(mutex_);
  command_ = c;
  cv_.notify_all();
}

TrackingSnapshot TrackingThread::snapshot() const {
  std::lock_guard lock(mutex_);
  return snapshot_;
}

void TrackingThread::loop(std::stop_token stop) {
  std::unique_ptr<sensor::SensorThread> sensor;
  std::unique_ptr<tracking::Tracker> tracker;
  bool scanning = false;
  int coverage_count = 0;
  bool was_lost = false;
  DepthFrame frame;
  std::vector<ImuSample> imu;
  auto fps_window_start = Clock::now();
  uint64_t fps_window_frames = 0;
  uint64_t frames_while_segmenting = 0;

  Config config = hooks_.config();
  auto open_sensor = [&] {
    const std::string uri = config.sensor.source;
    const bool realtime = !options_.replay.empty() && options_.replay_realtime;
    const sensor::CameraOptions camera = config.sensor.camera;
    sensor::SensorThreadOptions reading = sensor::thread_options(config.sensor);
    reading.lossless = !options_.replay.empty() && !options_.replay_realtime;  // --replay-fast
    sensor = std::make_unique<sensor::SensorThread>(
        [uri, realtime, camera] { return sensor::open_source(uri, realtime, camera); }, reading);
    sensor->start();
  };
  auto wait_for_command = [&](std::unique_lock<std::mutex>& lock) {
    cv_.wait_for(lock, stop, 100ms, [&] { return command_ != ScanCommand::none; });
  };

  while (!stop.stop_requested()) {
    beat_.beat();
    ScanCommand command;
    {
      std::unique_lock lock(mutex_);
      if (!sensor) wait_for_command(lock);
      command = std::exchange(command_, ScanCommand::none);
    }
    if (command == ScanCommand::start) {
      config = hooks_.config();
      // A replayed recording plays again from its start; a live camera keeps streaming.
      if (!options_.replay.empty() || !sensor) {
        sensor.reset();
        open_sensor();
      }
      tracker = std::make_unique<tracking::Tracker>(config.tracking);
      scanning = true;
      coverage_count = 0;
      log::notice("scan: started (source %s)", config.sensor.source.c_str());
    } else if ((command == ScanCommand::stop_keep || command == ScanCommand::stop_discard) && scanning) {
      scanning = false;
      if (command == ScanCommand::stop_keep && tracker) {
        const auto t0 = Clock::now();
        tracker->close_loop();
        const auto t1 = Clock::now();
        MapJob job = map_job(*tracker);
        const auto t2 = Clock::now();
        auto ms = [](Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
        log::notice("scan: done, %zu frames, %d keyframes, %d loop closures, map %zu points, tracker %.0f MB "
                    "(%.0f ms to close: loop %.0f, map %.0f)",
                    job.trajectory.size(), tracker->keyframe_count(), tracker->loop_closures(), job.map.size(),
                    double(tracker->memory_bytes()) / (1 << 20), ms(t2 - t0), ms(t1 - t0), ms(t2 - t1));
        if (!hooks_.map_done(std::move(job))) {
          // Perception still works on the previous scan and the refused job is gone: the
          // tracker still holds the map.
          log::warn("perception: busy, scan saved unsegmented");
          archive_.save_unprocessed(map_job(*tracker), "perception was still busy with the previous scan");
        }
      } else {
        log::notice("scan: cancelled");
      }
    }
    if (!sensor) continue;

    while (auto ev = sensor->next_event(0ms)) {
      if (ev->kind == sensor::SensorEvent::Kind::end) {
        if (scanning) {
          // The recording holds nothing more: the scan is as complete as it will get.
          log::notice("scan: end of recording");
          hooks_.coverage(1.0);
        }
      } else if (ev->kind == sensor::SensorEvent::Kind::fault) {
        log::error("camera: %s", ev->message.c_str());
        hooks_.notice("Camera problem: " + ev->message + ". Reconnecting.");
      } else {
        log::notice("camera: back");
        hooks_.notice("Camera is back.");
      }
    }

    const sensor::ReadStatus st = sensor->ring().pop(frame, imu, 100ms);
    if (st == sensor::ReadStatus::end) {
      if (!scanning) {
        sensor.reset();  // the recording is over and nothing is being scanned
      } else {
        // Drained: wait for main's stop (the coverage event above asked for it), not spin.
        std::unique_lock lock(mutex_);
        wait_for_command(lock);
      }
      continue;
    }
    if (st != sensor::ReadStatus::frame || !tracker) continue;
    // While the worker segments the scan the wearer is waiting for its result: every third frame
    // (10 Hz, the IMU samples of the skipped ones kept for the next) keeps the pose current for
    // someone standing still, and leaves the worker the CPU.
    if (!scanning && hooks_.perception_busy() && ++frames_while_segmenting % 3 != 0) continue;
    const Pose pose = tracker->track(frame, imu);
    imu.clear();
    const tracking::Quality q = tracker->quality();
    const tracking::Coverage cov = tracker->coverage();
    ++fps_window_frames;
    const double window_s = std::chrono::duration<double>(Clock::now() - fps_window_start).count();
    {
      std::lock_guard lock(mutex_);
      snapshot_.active = true;
      snapshot_.pose = pose;
      snapshot_.quality = q;
      snapshot_.coverage = cov;
      ++snapshot_.frames;
      snapshot_.dropped = sensor->ring().stats().dropped;
      if (window_s >= 1.0) {
        snapshot_.fps = double(fps_window_frames) / window_s;
        fps_window_frames = 0;
        fps_window_start = Clock::now();
      }
    }
    if (q.lost != was_lost) {
      if (q.lost) log::warn("tracking: lost (inliers %.0f %%)", 100.0 * q.inlier_share);
      else log::notice("tracking: recovered");
      was_lost = q.lost;
    }
    if (scanning && cov.count() != coverage_count) {
      coverage_count = cov.count();
      hooks_.coverage(coverage_count / 12.0);
    }
  }
  // Stopped mid-scan (SIGTERM, shutdown): what the wearer scanned so far is kept, unsegmented.
  if (scanning && tracker) archive_.save_unprocessed(map_job(*tracker), "the daemon stopped during the scan");
}

}  // namespace hida::daemon
