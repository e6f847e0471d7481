#include <gtest/gtest.h>

#include "fixtures.hpp"
#include "hida/core/error.hpp"
#include "sensor/sens.hpp"
#include "sensor/sources.hpp"

using namespace hida;
using namespace hida::sensor;
using namespace hida::sensor::test;
using namespace std::chrono_literals;

namespace {

SensHeader header(SensDepth depth, SensColor color, uint32_t w = 16, uint32_t h = 12) {
  SensHeader hd;
  hd.sensor_name = "StructureSensor";
  hd.depth_intrinsic << 14.5f, 0, 7.5f, 0, 0, 14.0f, 5.5f, 0, 0, 0, 1, 0, 0, 0, 0, 1;
  hd.color_intrinsic = hd.depth_intrinsic;
  hd.depth_compression = depth;
  hd.color_compression = color;
  hd.color_width = hd.depth_width = w;
  hd.color_height = hd.depth_height = h;
  hd.depth_shift = 1000;
  return hd;
}

std::vector<SensFrameInput> frames(const SensHeader& h, int n) {
  std::vector<SensFrameInput> out(n);
  for (int i = 0; i < n; ++i) {
    auto& f = out[i];
    f.depth_timestamp = f.color_timestamp = 1'000'000 + uint64_t(i) * 33'333;
    f.depth.resize(h.depth_width * h.depth_height);
    for (size_t p = 0; p < f.depth.size(); ++p) f.depth[p] = uint16_t(500 + i * 7 + p);
    f.rgb.resize(h.color_width * h.color_height * 3);
    for (size_t p = 0; p < f.rgb.size(); ++p) f.rgb[p] = uint8_t(i + p);
    f.camera_to_world(0, 3) = float(i);
  }
  return out;
}

}  // namespace

TEST(SensSource, RoundTripsEveryWritableCompression) {
  const auto dir = scratch_dir();
  for (SensDepth d : {SensDepth::raw_ushort, SensDepth::zlib_ushort})
    for (SensColor c : {SensColor::raw, SensColor::png}) {
      const SensHeader h = header(d, c);
      const auto in = frames(h, 3);
      SensImu imu{};
      imu.timestamp = 1'000'000;
      imu.rotation_rate[2] = 0.5;
      imu.gravity[1] = -1;
      const std::string path = (dir / strprintf("x%d%d.sens", int(d), int(c))).string();
      write_sens(path, h, in, {imu});
      auto src = open_source(path);
      const SourceInfo info = src->info();
      EXPECT_EQ(info.kind, "sens");
      EXPECT_EQ(info.frame_count, 3);
      EXPECT_FLOAT_EQ(info.depth_unit, 0.001f);
      EXPECT_FLOAT_EQ(float(info.intrinsics.fx), 14.5f);
      EXPECT_FLOAT_EQ(float(info.intrinsics.cy), 5.5f);
      EXPECT_NEAR(info.fps, 30.0, 0.01);
      EXPECT_TRUE(info.has_rgb);
      EXPECT_TRUE(info.has_imu);
      DepthFrame f;
      std::vector<ImuSample> imu_out;
      for (int i = 0; i < 3; ++i) {
        ASSERT_EQ(src->read(f, imu_out, 0ms), ReadStatus::frame);
        EXPECT_EQ(f.depth, in[i].depth);
        EXPECT_EQ(f.rgb, in[i].rgb);
        EXPECT_EQ(f.timestamp_ns, int64_t(in[i].depth_timestamp) * 1000);
      }
      EXPECT_EQ(src->read(f, imu_out, 0ms), ReadStatus::end);
      ASSERT_EQ(imu_out.size(), 1u);
      EXPECT_FLOAT_EQ(imu_out[0].gyro.z(), 0.5f);
      EXPECT_NEAR(imu_out[0].accel.y(), -9.80665f, 1e-5);
    }
}

TEST(SensSource, AFileTruncatedDuringReplayIsANamedErrorNotSigbus) {
  const auto dir = scratch_dir();
  const SensHeader h = header(SensDepth::raw_ushort, SensColor::raw, 64, 48);
  const std::string path = (dir / "shrinking.sens").string();
  write_sens(path, h, frames(h, 6));
  auto src = open_source(path);
  DepthFrame f;
  std::vector<ImuSample> imu;
  ASSERT_EQ(src->read(f, imu, 0ms), ReadStatus::frame);
  // Cut while it is replayed: a mapping of the file raised SIGBUS at the next frame.
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 3);
  std::string e;
  for (int i = 0; i < 5 && e.empty(); ++i) e = error_of([&] { src->read(f, imu, 0ms); });
  EXPECT_NE(e.find("shrinking.sens: cut short while being read"), std::string::npos) << e;
}

TEST(SensReader, WrongVersionTruncationAndCorruptDepthAreNamedErrors) {
  const auto dir = scratch_dir();
  const SensHeader h = header(SensDepth::zlib_ushort, SensColor::raw);
  const std::string good = (dir / "good.sens").string();
  write_sens(good, h, frames(h, 2));
  const auto bytes = read_bytes(good);

  auto bad = bytes;
  bad[0] = 3;
  EXPECT_NE(
      error_of([&] {
        SensReader(bad, "v3.sens");
      }).find("v3.sens: not a ScanNet .sens version 4 file (version field 3 at byte offset 0)"),
      std::string::npos);
  for (size_t len = 0; len + 8 < bytes.size(); len += 37) {
    std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + len);
    const std::string e = error_of([&] { SensReader(cut, "cut.sens"); });
    EXPECT_NE(e.find("cut.sens"), std::string::npos) << len;
    EXPECT_NE(e.find("byte offset"), std::string::npos) << len << ": " << e;
  }
  // Damage inside the first frame's zlib stream is found when the frame is decoded.
  auto corrupt = bytes;
  SensReader ok(bytes, "ok.sens");
  const size_t depth_at = size_t(ok.frames()[0].depth_offset);
  for (size_t k = 2; k < 12; ++k) corrupt[depth_at + k] ^= 0x5A;
  SensReader damaged(corrupt, "damaged.sens");
  std::vector<uint16_t> depth;
  const std::string e = error_of([&] { damaged.decode_depth(damaged.frames()[0], depth); });
  EXPECT_NE(e.find("damaged.sens: frame at byte offset"), std::string::npos) << e;

  SensHeader occi = h;
  occi.depth_compression = SensDepth::occi_ushort;
  EXPECT_NE(error_of([&] {
              write_sens((dir / "o.sens").string(), occi, frames(h, 1));
            }).find("cannot write"),
            std::string::npos);
}
