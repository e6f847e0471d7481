#include <gtest/gtest.h>

#include <algorithm>

#include "shared_data.hpp"
#include "bag_writer.hpp"
#include "fixtures.hpp"
#include "hida/core/error.hpp"
#include "sensor/rosbag.hpp"
#include "sensor/sources.hpp"

using namespace hida;
using namespace hida::sensor;
using namespace hida::sensor::test;
using namespace std::chrono_literals;

namespace {

const std::string kD435 = HIDA_SHARED_DIR "/data/realsense_d435_bag/single_depth_color_640x480.bag";

struct Played {
  std::vector<DepthFrame> frames;
  std::vector<ImuSample> imu;
  std::vector<size_t> imu_per_frame;
};

Played play(FrameSource& s) {
  Played p;
  DepthFrame f;
  while (s.read(f, p.imu, 0ms) == ReadStatus::frame) {
    p.frames.push_back(f);
    p.imu_per_frame.push_back(p.imu.size());
  }
  return p;
}

std::string write_fixture(const L515Fixture& fx, const std::string& name) {
  const auto path = scratch_dir() / name;
  write_bytes(path, fx.build());
  return path.string();
}

}  // namespace

TEST(BagSource, RealD435RecordingMatchesProvenance) {
  HIDA_REQUIRE_SHARED_DATA("realsense_d435_bag");
  auto src = open_source(kD435);
  const SourceInfo info = src->info();
  EXPECT_EQ(info.kind, "bag");
  EXPECT_EQ(info.frame_count, 2);
  EXPECT_FLOAT_EQ(info.depth_unit, 0.001f);  // "Depth Units" option, old convention
  EXPECT_EQ(info.intrinsics.width, 640);
  EXPECT_EQ(info.intrinsics.height, 480);
  EXPECT_NEAR(info.intrinsics.fx, 390.431, 1e-3);
  EXPECT_NEAR(info.intrinsics.fy, 390.431, 1e-3);
  EXPECT_NEAR(info.intrinsics.cx, 331.388, 1e-3);
  EXPECT_NEAR(info.intrinsics.cy, 242.187, 1e-3);
  Played p = play(*src);
  ASSERT_EQ(p.frames.size(), 2u);
  // PROVENANCE.md: 93.3 % valid, 0.341..3.182 m / 0.341..3.073 m.
  const double maxes[2] = {3.182, 3.073};
  for (int i = 0; i < 2; ++i) {
    const auto& f = p.frames[i];
    size_t valid = 0;
    uint16_t lo = 65535, hi = 0;
    for (uint16_t d : f.depth)
      if (d) {
        ++valid;
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
    EXPECT_NEAR(double(valid) / f.depth.size(), 0.933, 0.001);
    EXPECT_NEAR(lo * f.depth_unit, 0.341, 0.001);
    EXPECT_NEAR(hi * f.depth_unit, maxes[i], 0.001);
  }
  EXPECT_LT(p.frames[0].timestamp_ns, p.frames[1].timestamp_ns);

  // The single colour frame (mean RGB 122, 115, 102) is registered into the depth frames that
  // follow it. The colour camera is narrower (fx 613 vs 390 px over the same 640x480), so it
  // sees about (390/613)^2 = 40 % of the depth image.
  EXPECT_TRUE(info.has_rgb);
  const auto& f = p.frames.back();
  ASSERT_EQ(f.rgb.size(), 640u * 480 * 3);
  double sum[3] = {0, 0, 0};
  size_t coloured = 0, valid = 0;
  for (size_t i = 0; i < f.depth.size(); ++i) {
    if (!f.depth[i]) continue;
    ++valid;
    const uint8_t* c = &f.rgb[3 * i];
    if (!c[0] && !c[1] && !c[2]) continue;
    ++coloured;
    for (int k = 0; k < 3; ++k) sum[k] += c[k];
  }
  EXPECT_NEAR(double(coloured) / valid, 0.40, 0.05);
  EXPECT_NEAR(sum[0] / coloured, 122, 25);
  EXPECT_NEAR(sum[1] / coloured, 115, 25);
  EXPECT_NEAR(sum[2] / coloured, 102, 25);
  std::printf("D435 registered colour: %.1f %% of valid depth, mean RGB %.1f %.1f %.1f\n",
              100.0 * coloured / valid, sum[0] / coloured, sum[1] / coloured, sum[2] / coloured);
}

TEST(BagSource, L515LayoutWithDepthUnitsTrailer) {
  L515Fixture fx;
  fx.depth_unit = 0.0005f;  // differs from the option value's default to prove the trailer wins
  auto src = open_source(write_fixture(fx, "l515.bag"));
  const SourceInfo info = src->info();
  EXPECT_EQ(info.frame_count, 4);
  EXPECT_DOUBLE_EQ(info.fps, 30.0);
  EXPECT_FLOAT_EQ(info.depth_unit, 0.0005f);
  EXPECT_DOUBLE_EQ(info.intrinsics.fx, 7.5);
  EXPECT_DOUBLE_EQ(info.intrinsics.cy, 2.75);
  EXPECT_TRUE(info.has_imu);
  Played p = play(*src);
  ASSERT_EQ(p.frames.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    const auto& f = p.frames[i];
    EXPECT_EQ(f.sequence, uint64_t(i));
    EXPECT_EQ(f.timestamp_ns, 5'000'000'000 + i * 33'333'333);
    EXPECT_EQ(f.depth[3 * 8 + 5], 1000 + 100 * i + 30 + 5);
    EXPECT_FLOAT_EQ(f.depth_unit, 0.0005f);
  }
  // 7 gyro samples per frame, each carrying the latest accel; all before their frame.
  ASSERT_EQ(p.imu.size(), 28u);
  EXPECT_EQ(p.imu_per_frame[0], 7u);
  EXPECT_NEAR(p.imu[3].gyro.x(), 0.03f, 1e-6);
  EXPECT_NEAR(p.imu[3].accel.y(), -9.8f, 1e-6);
  for (size_t k = 1; k < p.imu.size(); ++k)
    EXPECT_LT(p.imu[k - 1].timestamp_ns, p.imu[k].timestamp_ns);

  // Colour registered through intrinsics + extrinsics: a 1 mm shift at ~0.5 m moves by
  // fx * 0.001 / z = 0.015 px, so each depth pixel picks its own colour pixel.
  EXPECT_TRUE(info.has_rgb);
  const auto& f = p.frames[2];
  ASSERT_EQ(f.rgb.size(), 8u * 6 * 3);
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 8; ++x) {
      const uint8_t* c = &f.rgb[3 * (y * 8 + x)];
      EXPECT_EQ(c[0], 10 * x);
      EXPECT_EQ(c[1], 10 * y);
      EXPECT_EQ(c[2], 2);  // the colour frame recorded just before depth frame 2
    }
}

TEST(BagSource, OlderBagTakesUnitsFromTheOptionTopic) {
  L515Fixture fx;
  fx.new_units = false;  // frame_id "0", no trailer, "Depth Units" with a space
  auto src = open_source(write_fixture(fx, "old.bag"));
  EXPECT_FLOAT_EQ(src->info().depth_unit, 0.00025f);
  Played p = play(*src);
  ASSERT_EQ(p.frames.size(), 4u);
  EXPECT_FLOAT_EQ(p.frames[2].depth_unit, 0.00025f);
}

TEST(BagSource, EveryCompressionAndUnindexedChunksReadAlike) {
  L515Fixture ref;
  Played want = play(*open_source(write_fixture(ref, "ref.bag")));
  for (const char* comp : {"none", "bz2", "lz4"}) {
    for (bool index : {true, false}) {
      L515Fixture fx;
      fx.compression = comp;
      fx.index = index;
      fx.chunk_bytes = 700;  // many chunks
      Played got =
          play(*open_source(write_fixture(fx, std::string(comp) + (index ? "-i" : "-u") + ".bag")));
      ASSERT_EQ(got.frames.size(), want.frames.size()) << comp << index;
      for (size_t i = 0; i < got.frames.size(); ++i)
        EXPECT_EQ(got.frames[i].depth, want.frames[i].depth);
      EXPECT_EQ(got.imu.size(), want.imu.size());
    }
  }
}

TEST(BagSource, WrongMagicTruncationAndCorruptionAreNamedErrors) {
  const auto bytes = L515Fixture().build();
  const auto dir = scratch_dir();
  const std::string path = (dir / "bad.bag").string();
  auto attempt = [&](const std::vector<uint8_t>& b) {
    write_bytes(path, b);
    return error_of([&] {
      auto s = open_source(path);
      DepthFrame f;
      std::vector<ImuSample> imu;
      while (s->read(f, imu, 0ms) == ReadStatus::frame) {}
    });
  };
  auto wrong = bytes;
  wrong[9] = '1';
  EXPECT_EQ(attempt(wrong), path + ": not a ROS bag v2.0 (bad magic at byte offset 0)");

  // Every truncation is an error naming the file and an offset, or (cut exactly between two
  // trailing records) a clean prefix that still plays every frame; never a crash.
  for (size_t len = 13; len < bytes.size(); len += std::max<size_t>(1, bytes.size() / 97)) {
    const std::string e = attempt(std::vector<uint8_t>(bytes.begin(), bytes.begin() + len));
    if (e.empty()) {
      EXPECT_EQ(open_source(path)->info().frame_count, 4) << len;
      continue;
    }
    EXPECT_NE(e.find(path), std::string::npos) << len << ": " << e;
    EXPECT_NE(e.find("byte offset"), std::string::npos) << len << ": " << e;
  }
  // A damaged LZ4 frame magic at the start of the first chunk's payload (LRS writes LZ4 frames
  // without checksums, so damage inside literals is only caught where it breaks a record).
  auto corrupt = bytes;
  const size_t payload = 13 + 4096 + 48;  // bag header record, then the chunk record's header
  ASSERT_EQ(corrupt[payload], 0x04);      // LZ4 frame magic 0x184D2204, little-endian
  corrupt[payload] ^= 0xFF;
  const std::string e = attempt(corrupt);
  EXPECT_NE(e.find(path), std::string::npos) << e;
  EXPECT_NE(e.find("byte offset"), std::string::npos) << e;
}

TEST(BagSource, ABagTruncatedDuringReplayIsANamedErrorNotSigbus) {
  const auto bytes = L515Fixture().build();
  const auto path = scratch_dir() / "shrinking.bag";
  write_bytes(path, bytes);
  auto src = open_source(path.string());
  // Cut to its first chunk's header while it is replayed: a mapping of it raised SIGBUS.
  std::filesystem::resize_file(path, 13 + 4096 + 60);
  DepthFrame f;
  std::vector<ImuSample> imu;
  std::string e;
  for (int i = 0; i < 8 && e.empty(); ++i) e = error_of([&] { src->read(f, imu, 0ms); });
  EXPECT_NE(e.find("shrinking.bag: cut short while being read"), std::string::npos) << e;
}

TEST(BagSource, ImageSizesNoDepthCameraGivesAreNamedErrors) {
  L515Fixture fx;
  fx.width = 9000;  // camera_info and images alike: wider than any depth camera
  fx.height = 1;
  const auto path = scratch_dir() / "wide.bag";
  write_bytes(path, fx.build());
  const std::string e = error_of([&] { open_source(path.string()); });
  EXPECT_NE(e.find("wide.bag: depth image size 9000x1 outside 1..8192"), std::string::npos) << e;
}
