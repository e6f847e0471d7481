// The simulator's folder replays through the TUM source with what the simulator rendered:
// the contract between `hida sim` and every consumer of recordings.
#include <gtest/gtest.h>

#include <cmath>

#include "fixtures.hpp"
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
