// The raw stream hidad keeps of a scan: written beside the tracker, a recording that replays the
// frames it holds exactly, and kept only by the newest saved scans.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>
#include <nlohmann/json.hpp>

#include "daemon/raw_recording.hpp"
#include "daemon/scan_archive.hpp"
#include "hida/sensor/sensor.hpp"

namespace fs = std::filesystem;
using namespace hida;
using namespace hida::daemon;
using namespace std::chrono_literals;

namespace {

std::string fresh_dir(const std::string& name) {
  const fs::path dir = fs::path(HIDA_TEST_TMP) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

// Frame k of a 32x24 scan: depth that differs per frame and pixel, at 1 mm per count.
DepthFrame frame(int k) {
  DepthFrame f;
  f.width = 32;
  f.height = 24;
  f.depth_unit = 0.001f;
  f.intrinsics.width = 32;
  f.intrinsics.height = 24;
  f.intrinsics.fx = f.intrinsics.fy = 30.0;
  f.intrinsics.cx = 15.5;
  f.intrinsics.cy = 11.5;
  f.timestamp_ns = 1'000'000'000 + int64_t(k) * 33'333'333;
  f.sequence = uint64_t(k);
  f.depth.resize(32 * 24);
  for (size_t i = 0; i < f.depth.size(); ++i) f.depth[i] = uint16_t(1000 + 7 * k + i % 97);
  return f;
}

}  // namespace

TEST(RawRecording, IsARecordingThatReplaysTheFramesItKept) {
  const std::string dir = fresh_dir("raw-replays") + "/raw";
  std::map<int64_t, DepthFrame> added;
  std::optional<RawRecording::Done> done;
  {
    RawRecording raw(dir, frame(0), 30);
    for (int k = 0; k < 40; ++k) {
      const DepthFrame f = frame(k);
      ImuSample gyro;
      gyro.timestamp_ns = f.timestamp_ns - 1'000'000;
      gyro.gyro = Eigen::Vector3f(0.1f, 0, 0);
      gyro.accel = Eigen::Vector3f(0, 0, 9.8f);
      raw.add(f, std::span<const ImuSample>(&gyro, 1));
      added[f.timestamp_ns] = f;
      std::this_thread::sleep_for(2ms);  // a camera's pace, faster than 30 Hz
    }
    done = raw.finish();
  }  // the destructor of a finished recording leaves its folder
  ASSERT_TRUE(done);
  EXPECT_EQ(done->dir, dir);
  EXPECT_EQ(done->stats.frames + done->stats.dropped, 40);  // what the ring dropped is counted
  EXPECT_GT(done->stats.frames, 0);

  auto source = sensor::open_source(dir, false, {});
  EXPECT_EQ(source->info().frame_count, done->stats.frames);
  EXPECT_NEAR(source->info().intrinsics.fx, 30.0, 1e-9);
  DepthFrame got;
  std::vector<ImuSample> imu;
  int frames = 0;
  while (source->read(got, imu, 1s) == sensor::ReadStatus::frame) {
    ++frames;
    // Each frame is one that was added, its depth to the recording's 0.2 mm step.
    const auto it = added.lower_bound(got.timestamp_ns - 1000);
    ASSERT_NE(it, added.end());
    ASSERT_LE(std::llabs(it->first - got.timestamp_ns), 1000);
    ASSERT_EQ(got.depth.size(), it->second.depth.size());
    for (size_t i = 0; i < got.depth.size(); i += 37)
      EXPECT_NEAR(got.depth_m(int(i % 32), int(i / 32)),
                  it->second.depth_m(int(i % 32), int(i / 32)), 2e-4);
  }
  EXPECT_EQ(frames, done->stats.frames);
  EXPECT_FALSE(imu.empty());
}

TEST(RawRecording, OneNotFinishedIsDeletedAndAnUnwritableFolderIsNoCrash) {
  const std::string base = fresh_dir("raw-discarded");
  {
    RawRecording raw(base + "/raw", frame(0), 30);
    raw.add(frame(0), {});
  }
  EXPECT_FALSE(fs::exists(base + "/raw"));
  std::ofstream(base + "/a-file") << "x";
  RawRecording blocked(base + "/a-file/raw", frame(0), 30);  // under a file: cannot be created
  blocked.add(frame(0), {});
  EXPECT_FALSE(blocked.finish());
}

TEST(ScanArchive, OnlyTheNewestScansKeepTheirRawStream) {
  Settings settings;
  settings.state_dir = fresh_dir("raw-archive");
  settings.keep_raw_scans = 2;
  ScanArchive archive(settings, [](const std::string&) {});
  ASSERT_TRUE(archive.keeps_raw());
  for (int n = 1; n <= 3; ++n) {
    MapJob job;
    job.map.xyz = {{0, 0, 1}, {0, 1, 1}};
    job.trajectory.resize(2);
    job.raw_dir = archive.raw_staging_dir(n);
    fs::create_directories(job.raw_dir);
    std::ofstream(job.raw_dir + "/depth.txt") << "# scan " << n << "\n";
    job.raw.frames = 10 * n;
    archive.save_unprocessed(job, "test");
    EXPECT_FALSE(fs::exists(job.raw_dir));  // moved, not copied
  }
  const std::string scans = settings.state_dir + "/scans/";
  EXPECT_FALSE(fs::exists(scans + "1/raw"));
  EXPECT_TRUE(fs::exists(scans + "1/cloud.ply"));  // the scan itself stays
  for (int id : {2, 3}) {
    std::ifstream depth(scans + std::to_string(id) + "/raw/depth.txt");
    std::string line;
    std::getline(depth, line);
    EXPECT_EQ(line, "# scan " + std::to_string(id));
    const auto summary =
        nlohmann::json::parse(std::ifstream(scans + std::to_string(id) + "/summary.json"));
    EXPECT_EQ(summary["raw"]["frames"].get<int>(), 10 * id);
  }
}
