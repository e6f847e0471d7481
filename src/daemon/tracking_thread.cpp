#include "tracking_thread.hpp"

#include <utility>

#include "hida/core/log.hpp"
#include "hida/sensor/sensor.hpp"
#include "hida/wording/wording.hpp"

namespace hida::daemon {

using namespace std::chrono_literals;

namespace {

MapJob map_job(const tracking::Tracker& tracker, int scan) {
  MapJob job;
  job.scan = scan;
  job.map = tracker.map();
  job.gravity_aligned = tracker.gravity_aligned();
  job.trajectory = tracker.trajectory();
  job.scan_origin = job.trajectory.empty()
                        ? Eigen::Vector3d::Zero()
                        : Eigen::Vector3d(job.trajectory.front().world_from_sensor.translation());
  job.scan_end = Clock::now();
  return job;
}

}  // namespace

TrackingThread::TrackingThread(const DaemonOptions& options, ScanArchive& archive, Hooks hooks)
    : options_(options),
      archive_(archive),
      hooks_(std::move(hooks)),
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

void TrackingThread::open_sensor() {
  const std::string uri = config_.sensor.source;
  const bool realtime = !options_.replay.empty() && options_.replay_realtime;
  const sensor::CameraOptions camera = config_.sensor.camera;
  sensor::SensorThreadOptions reading = sensor::thread_options(config_.sensor);
  reading.lossless = !options_.replay.empty() && !options_.replay_realtime;  // --replay-fast
  if (sensor::is_camera_uri(uri)) {
    if (!usb_) usb_ = std::make_unique<sensor::UsbWatch>();
    reading.devices = usb_.get();
  }
  sensor_ = std::make_unique<sensor::SensorThread>(
      [uri, realtime, camera] { return sensor::open_source(uri, realtime, camera); }, reading);
  sensor_->start();
}

void TrackingThread::wait_for_command(std::unique_lock<std::mutex>& lock, std::stop_token stop) {
  cv_.wait_for(lock, stop, 100ms, [&] { return command_ != ScanCommand::none; });
}

void TrackingThread::start_scan() {
  config_ = hooks_.config();
  // A replayed recording plays again from its start; a live camera keeps streaming.
  if (!options_.replay.empty() || !sensor_) {
    sensor_.reset();
    open_sensor();
  }
  tracker_ = std::make_unique<tracking::Tracker>(config_.tracking);
  raw_.reset();
  scanning_ = true;
  coverage_count_ = 0;
  log::notice("scan: started (source %s)", config_.sensor.source.c_str());
}

void TrackingThread::stop_scan(bool keep) {
  scanning_ = false;
  if (!keep || !tracker_) {
    raw_.reset();
    log::notice("scan: cancelled");
    return;
  }
  const auto t0 = Clock::now();
  tracker_->close_loop();
  const auto t1 = Clock::now();
  MapJob job = finished_job();
  const auto t2 = Clock::now();
  auto ms = [](Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
  log::notice(
      "scan: done, %zu frames, %d keyframes, %d loop closures, map %zu points, tracker %.0f MB "
      "(%.0f ms to close: loop %.0f, map %.0f)",
      job.trajectory.size(), tracker_->keyframe_count(), tracker_->loop_closures(), job.map.size(),
      double(tracker_->memory_bytes()) / (1 << 20), ms(t2 - t0), ms(t1 - t0), ms(t2 - t1));
  const std::string raw_dir = job.raw_dir;
  const sensor::RecordStats raw = job.raw;
  if (!hooks_.map_done(std::move(job))) {
    // Perception still works on the previous scan and the refused job is gone: the tracker
    // still holds the map, and the raw folder is still in place.
    log::warn("perception: busy, scan saved unsegmented");
    MapJob unsegmented = map_job(*tracker_, scan_);
    unsegmented.raw_dir = raw_dir;
    unsegmented.raw = raw;
    archive_.save_unprocessed(unsegmented, "perception was still busy with the previous scan");
  }
}

MapJob TrackingThread::finished_job() {
  MapJob job = map_job(*tracker_, scan_);
  if (raw_) {
    const auto t0 = Clock::now();
    if (auto done = raw_->finish()) {
      log::notice(
          "scan: raw recording of %lld frames (%lld dropped), %lld IMU samples, %.1f s; finished "
          "in %.0f ms",
          (long long)done->stats.frames, (long long)done->stats.dropped, (long long)done->stats.imu,
          done->stats.seconds,
          std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      job.raw_dir = done->dir;
      job.raw = done->stats;
    }
    raw_.reset();
  }
  return job;
}

void TrackingThread::record_raw(const DepthFrame& frame, const std::vector<ImuSample>& imu) {
  if (!archive_.keeps_raw()) return;
  if (!raw_) {
    try {
      raw_ = std::make_unique<RawRecording>(archive_.raw_staging_dir(++raw_recordings_), frame,
                                            config_.sensor.camera.fps);
    } catch (const std::exception& e) {
      log::error("scan: no raw recording: %s", e.what());
      return;
    }
  }
  raw_->add(frame, imu);
}

void TrackingThread::pass_on_sensor_events() {
  while (auto ev = sensor_->next_event(0ms)) {
    if (ev->kind == sensor::SensorEvent::Kind::end) {
      if (scanning_) {
        // The recording holds nothing more: the scan is as complete as it will get.
        log::notice("scan: end of recording");
        hooks_.coverage(1.0);
      }
    } else if (ev->kind == sensor::SensorEvent::Kind::fault) {
      log::error("camera: %s", ev->message.c_str());
      hooks_.notice(wording::camera_problem(ev->message));
    } else {
      log::notice("camera: back");
      hooks_.notice(wording::kCameraBack);
    }
  }
}

void TrackingThread::track(const DepthFrame& frame, const std::vector<ImuSample>& imu) {
  const Pose pose = tracker_->track(frame, imu);
  const tracking::Quality q = tracker_->quality();
  const tracking::Coverage cov = tracker_->coverage();
  ++fps_window_frames_;
  const double window_s = std::chrono::duration<double>(Clock::now() - fps_window_start_).count();
  {
    std::lock_guard lock(mutex_);
    snapshot_.active = true;
    snapshot_.pose = pose;
    snapshot_.quality = q;
    snapshot_.coverage = cov;
    ++snapshot_.frames;
    snapshot_.dropped = sensor_->ring().stats().dropped;
    if (window_s >= 1.0) {
      snapshot_.fps = double(fps_window_frames_) / window_s;
      fps_window_frames_ = 0;
      fps_window_start_ = Clock::now();
    }
  }
  if (q.lost != was_lost_) {
    if (q.lost) log::warn("tracking: lost (inliers %.0f %%)", 100.0 * q.inlier_share);
    else log::notice("tracking: recovered");
    was_lost_ = q.lost;
  }
  if (scanning_ && cov.count() != coverage_count_) {
    coverage_count_ = cov.count();
    hooks_.coverage(coverage_count_ / 12.0);
  }
}

void TrackingThread::loop(std::stop_token stop) {
  config_ = hooks_.config();
  DepthFrame frame;
  std::vector<ImuSample> imu;
  uint64_t frames_while_segmenting = 0;
  while (!stop.stop_requested()) {
    beat_.beat();
    ScanCommand command;
    {
      std::unique_lock lock(mutex_);
      if (!sensor_) wait_for_command(lock, stop);
      command = std::exchange(command_, ScanCommand::none);
    }
    if (command == ScanCommand::start) ++scan_;
    // This round's lines are about the scan that runs, starts or stops in it.
    const log::ScanScope scope(scanning_ || command == ScanCommand::start ? scan_ : 0);
    if (command == ScanCommand::start) start_scan();
    else if ((command == ScanCommand::stop_keep || command == ScanCommand::stop_discard) &&
             scanning_)
      stop_scan(command == ScanCommand::stop_keep);
    if (!sensor_) continue;

    pass_on_sensor_events();
    const sensor::ReadStatus st = sensor_->ring().pop(frame, imu, 100ms);
    if (st == sensor::ReadStatus::end) {
      if (!scanning_) {
        sensor_.reset();  // the recording is over and nothing is being scanned
      } else {
        // Drained: wait for main's stop (the coverage event above asked for it), not spin.
        std::unique_lock lock(mutex_);
        wait_for_command(lock, stop);
      }
      continue;
    }
    if (st != sensor::ReadStatus::frame || !tracker_) continue;
    // While the worker segments the scan the wearer is waiting for its result: every third frame
    // (10 Hz, the IMU samples of the skipped ones kept for the next) keeps the pose current for
    // someone standing still, and leaves the worker the CPU.
    if (!scanning_ && hooks_.perception_busy() && ++frames_while_segmenting % 3 != 0) continue;
    if (scanning_) record_raw(frame, imu);
    track(frame, imu);
    imu.clear();
  }
  // Stopped mid-scan (SIGTERM, shutdown): what the wearer scanned so far is kept, unsegmented.
  const log::ScanScope scope(scan_);
  if (scanning_ && tracker_)
    archive_.save_unprocessed(finished_job(), "the daemon stopped during the scan");
}

}  // namespace hida::daemon
