// The simulator's folder replays through the TUM source with what the simulator rendered:
// the contract between `hida sim` and every consumer of recordings.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "fixtures.hpp"
#include "hida/core/error.hpp"
#include "hida/sensor/sensor.hpp"
#include "hida/sim/sim.hpp"

using namespace hida;
using namespace hida::sensor;
using namespace std::chrono_literals;

TEST(SimReplay, FolderReplaysTheRenderedFramesAndImu) {
  sim::SimOptions o;
  o.seed = 7;
  o.duration_s = 0.2;  // 6 frames at 640x480
  o.threads = 1;
  const sim::Recording rec = sim::simulate(o);
  const auto dir = test::scratch_dir() / "rec";
  sim::write_recording(rec, dir.string());

  auto src = open_source(dir.string());
  const SourceInfo info = src->info();
  EXPECT_EQ(info.frame_count, int64_t(rec.frames.size()));
  EXPECT_NEAR(info.fps, o.fps, 0.01);
  EXPECT_FLOAT_EQ(info.depth_unit, 1.0f / 5000);
  EXPECT_EQ(info.intrinsics.width, rec.intrinsics.width);
  EXPECT_NEAR(info.intrinsics.fx, rec.intrinsics.fx, 1e-6);
  EXPECT_NEAR(info.intrinsics.cy, rec.intrinsics.cy, 1e-6);
  EXPECT_TRUE(info.has_rgb);
  EXPECT_TRUE(info.has_imu);

  DepthFrame f;
  std::vector<ImuSample> imu;
  for (const DepthFrame& want : rec.frames) {
    ASSERT_EQ(src->read(f, imu, 0ms), ReadStatus::frame);
    ASSERT_EQ(f.depth.size(), want.depth.size());
    EXPECT_NEAR(double(f.timestamp_ns), double(want.timestamp_ns), 1e3);  // 6 decimals in the lists
    double worst = 0;
    for (size_t i = 0; i < f.depth.size(); ++i)
      worst = std::max(worst, std::abs(f.depth_m(int(i % f.width), int(i / f.width)) -
                                       double(want.depth[i]) * want.depth_unit));
    EXPECT_LE(worst, 0.5 / 5000 + 1e-6);  // quantisation to 1/5000 m only
    EXPECT_EQ(f.rgb, want.rgb);
  }
  EXPECT_EQ(src->read(f, imu, 0ms), ReadStatus::end);
  // Every sample up to the last frame, in order, with its values.
  size_t expected = 0;
  for (const auto& s : rec.imu) expected += s.timestamp_ns <= rec.frames.back().timestamp_ns + 1000;
  ASSERT_EQ(imu.size(), expected);
  EXPECT_NEAR(imu[0].accel.y(), rec.imu[0].accel.y(), 1e-5);
  EXPECT_NEAR(imu[0].gyro.z(), rec.imu[0].gyro.z(), 1e-5);
}

// `hida record` of a recording: the folder it writes replays the same frames, IMU and camera.
TEST(SimReplay, ARecordedFolderReplaysWhatWasRecorded) {
  sim::SimOptions o;
  o.seed = 11;
  o.duration_s = 0.3;
  o.threads = 1;
  const auto scratch = test::scratch_dir();  // fresh on each call: once per test
  const auto src_dir = scratch / "record-src";
  sim::simulate_to_folder(o, src_dir.string());
  const auto out_dir = scratch / "record-out";
  const RecordStats stats = record_to_folder(src_dir.string(), out_dir.string(), 0);
  auto a = open_source(src_dir.string());
  auto b = open_source(out_dir.string());
  EXPECT_EQ(stats.frames, a->info().frame_count);
  EXPECT_EQ(b->info().frame_count, a->info().frame_count);
  EXPECT_NEAR(b->info().intrinsics.fx, a->info().intrinsics.fx, 1e-9);
  EXPECT_EQ(b->info().intrinsics.height, a->info().intrinsics.height);
  EXPECT_TRUE(b->info().has_rgb);
  EXPECT_TRUE(b->info().has_imu);
  DepthFrame fa, fb;
  std::vector<ImuSample> ia, ib;
  while (a->read(fa, ia, 0ms) == ReadStatus::frame) {
    ASSERT_EQ(b->read(fb, ib, 0ms), ReadStatus::frame);
    EXPECT_EQ(fb.timestamp_ns, fa.timestamp_ns);
    EXPECT_EQ(fb.depth, fa.depth);  // both at 1/5000 m: the same counts
    EXPECT_EQ(fb.rgb, fa.rgb);
  }
  EXPECT_EQ(b->read(fb, ib, 0ms), ReadStatus::end);
  ASSERT_EQ(ib.size(), ia.size());
  EXPECT_EQ(stats.imu, int64_t(ia.size()));
  EXPECT_NEAR(ib.back().gyro.z(), ia.back().gyro.z(), 1e-6);
  // A second recording limited to 0.1 s keeps the first frames only.
  const auto short_dir = scratch / "record-short";
  const RecordStats part = record_to_folder(src_dir.string(), short_dir.string(), 0.1);
  EXPECT_GT(part.frames, 1);
  EXPECT_LT(part.frames, stats.frames);
  EXPECT_LE(part.seconds, 0.1 + 1e-9);
}

TEST(SimReplay, RecordingWhatCannotBeOpenedWritesNothing) {
  const auto out_dir = test::scratch_dir() / "record-none";
  EXPECT_THROW(
      record_to_folder((test::scratch_dir() / "no-such-rec").string(), out_dir.string(), 0), Error);
  EXPECT_FALSE(std::filesystem::exists(out_dir));
}
