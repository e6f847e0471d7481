// open_source(): picks the source for a URI; real-time pacing for recordings.
#include <filesystem>
#include <thread>

#include "hida/core/error.hpp"
#include "sources.hpp"

namespace fs = std::filesystem;

namespace hida::sensor {

namespace {

class PacedSource final : public FrameSource {
 public:
  explicit PacedSource(std::unique_ptr<FrameSource> inner) : inner_(std::move(inner)) {}
  SourceInfo info() const override { return inner_->info(); }
  std::string last_fault() const override { return inner_->last_fault(); }

  ReadStatus read(DepthFrame& frame, std::vector<ImuSample>& imu,
                  std::chrono::milliseconds timeout) override {
    if (!pending_) {
      const ReadStatus s = inner_->read(next_, next_imu_, timeout);
      if (s != ReadStatus::frame) return s;
      pending_ = true;
    }
    const auto now = std::chrono::steady_clock::now();
    if (!started_) {
      started_ = true;
      start_wall_ = now;
      start_stamp_ = next_.timestamp_ns;
    }
    const auto due = start_wall_ + std::chrono::nanoseconds(next_.timestamp_ns - start_stamp_);
    if (due > now + timeout) {
      std::this_thread::sleep_for(timeout);
      return ReadStatus::timeout;
    }
    std::this_thread::sleep_until(due);
    std::swap(frame, next_);  // buffers circulate, nothing is copied or allocated
    imu.insert(imu.end(), next_imu_.begin(), next_imu_.end());
    next_imu_.clear();
    pending_ = false;
    return ReadStatus::frame;
  }

 private:
  std::unique_ptr<FrameSource> inner_;
  DepthFrame next_;
  std::vector<ImuSample> next_imu_;
  bool pending_ = false, started_ = false;
  std::chrono::steady_clock::time_point start_wall_;
  int64_t start_stamp_ = 0;
};

bool has_extension(const std::string& uri, const char* ext) {
  return fs::path(uri).extension() == ext;
}

}  // namespace

std::unique_ptr<FrameSource> pace_in_real_time(std::unique_ptr<FrameSource> source) {
  return std::make_unique<PacedSource>(std::move(source));
}

bool is_camera_uri(const std::string& uri) {
  return uri == "live" || uri == "auto" || uri == "l515" || uri == "d400";
}

std::unique_ptr<FrameSource> open_source(const std::string& uri, bool realtime,
                                         const CameraOptions& camera) {
  if (is_camera_uri(uri)) return open_camera(uri, camera);
  std::unique_ptr<FrameSource> source;
  if (fs::is_directory(uri)) source = open_tum_folder(uri);
  else if (!fs::exists(uri)) fail("%s: no such file or folder", uri.c_str());
  else if (has_extension(uri, ".bag")) source = open_bag_file(uri);
  else if (has_extension(uri, ".sens")) source = open_sens_file(uri);
  else fail("%s: unknown recording type (expected a folder, .bag or .sens)", uri.c_str());
  return realtime ? pace_in_real_time(std::move(source)) : std::move(source);
}

}  // namespace hida::sensor
