#include <gtest/gtest.h>

#include <cmath>

#include "shared_data.hpp"
#include "fixtures.hpp"
#include "hida/core/error.hpp"
#include "sensor/image_codec.hpp"
#include "sensor/sources.hpp"

using namespace hida;
using namespace hida::sensor;
using namespace hida::sensor::test;
using namespace std::chrono_literals;

namespace {

const std::string kShared = HIDA_SHARED_DIR "/data";

struct Played {
  std::vector<DepthFrame> frames;
  std::vector<ImuSample> imu;
};

Played play(FrameSource& s) {
  Played p;
  DepthFrame f;
  while (s.read(f, p.imu, 100ms) == ReadStatus::frame) p.frames.push_back(f);
  return p;
}

double valid_share(const DepthFrame& f) {
  size_t n = 0;
  for (auto d : f.depth) n += d != 0;
  return double(n) / double(f.depth.size());
}

double median_m(const DepthFrame& f) {
  std::vector<uint16_t> v;
  for (auto d : f.depth)
    if (d) v.push_back(d);
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2] * double(f.depth_unit);
}

}  // namespace

TEST(TumSource, RealFreiburg1MatchesProvenance) {
  HIDA_REQUIRE_SHARED_DATA("tum_rgbd");
  auto src = open_source(kShared + "/tum_rgbd/fr1_xyz");
  const SourceInfo info = src->info();
  EXPECT_EQ(info.kind, "tum");
  EXPECT_EQ(info.frame_count, 2);
  EXPECT_FLOAT_EQ(info.depth_unit, 1.0f / 5000);
  EXPECT_NEAR(info.intrinsics.fx, 517.3, 0.01);
  EXPECT_NEAR(info.intrinsics.cy, 255.3, 0.02);
  EXPECT_EQ(info.intrinsics.distortion, CameraIntrinsics::Distortion::brown_conrady);
  EXPECT_TRUE(info.has_rgb);
  Played p = play(*src);
  ASSERT_EQ(p.frames.size(), 2u);
  // PROVENANCE.md: 74.8 % / 75.2 % valid, medians 1.175 / 1.111 m; rgb 175304 <-> depth 160407.
  EXPECT_NEAR(valid_share(p.frames[0]), 0.748, 0.002);
  EXPECT_NEAR(valid_share(p.frames[1]), 0.752, 0.002);
  EXPECT_NEAR(median_m(p.frames[0]), 1.175, 0.002);
  EXPECT_NEAR(median_m(p.frames[1]), 1.111, 0.002);
  EXPECT_EQ(p.frames[0].timestamp_ns, 1305031102160407000);
  EXPECT_EQ(p.frames[0].rgb.size(), 640u * 480 * 3);
  EXPECT_EQ(p.frames[0].width, 640);
}

TEST(TumSource, RealFreiburg3UsesItsIntrinsics) {
  HIDA_REQUIRE_SHARED_DATA("tum_rgbd");
  auto src = open_source(kShared + "/tum_rgbd/fr3_long_office_household");
  EXPECT_NEAR(src->info().intrinsics.fx, 535.4, 1e-9);
  EXPECT_EQ(src->info().intrinsics.distortion, CameraIntrinsics::Distortion::none);
  Played p = play(*src);
  ASSERT_EQ(p.frames.size(), 2u);
  EXPECT_NEAR(valid_share(p.frames[0]), 0.808, 0.002);
  EXPECT_NEAR(median_m(p.frames[0]), 2.415, 0.002);
}

TEST(TumSource, IclNuimRedwoodLayouts) {
  HIDA_REQUIRE_SHARED_DATA("icl_nuim_livingroom1");
  auto micro = open_source(kShared + "/icl_nuim_livingroom1/micro_211frames");
  EXPECT_EQ(micro->info().frame_count, 211);
  EXPECT_FLOAT_EQ(micro->info().depth_unit, 0.001f);
  EXPECT_DOUBLE_EQ(micro->info().intrinsics.fx, 525.0);
  EXPECT_TRUE(micro->info().has_rgb);

  auto five = open_source(kShared + "/icl_nuim_livingroom1/open3d_testdata_5frames");
  Played p = play(*five);
  ASSERT_EQ(p.frames.size(), 5u);
  for (const auto& f : p.frames) {
    EXPECT_NEAR(valid_share(f), 0.873, 0.006);  // 87.0-87.6 %
    EXPECT_EQ(f.rgb.size(), 640u * 480 * 3);    // JPEG colour decoded
  }
  EXPECT_NEAR(median_m(p.frames[0]), 1.861, 0.1);
}

// A folder as `hida sim` writes it: intrinsics.json and imu.txt next to the TUM lists.
TEST(TumSource, SimulatorFolderWithIntrinsicsAndImu) {
  const auto dir = scratch_dir();
  std::filesystem::create_directories(dir / "depth");
  std::filesystem::create_directories(dir / "rgb");
  std::string depth_list = "# depth\n", rgb_list = "# rgb\n",
              imu = "# timestamp gx gy gz ax ay az\n";
  std::vector<uint16_t> depth(8 * 6);
  std::vector<uint8_t> rgb(8 * 6 * 3);
  for (int i = 0; i < 3; ++i) {
    for (size_t p = 0; p < depth.size(); ++p) depth[p] = uint16_t(1000 + 10 * i + p);
    for (size_t p = 0; p < rgb.size(); ++p) rgb[p] = uint8_t(i * 40 + p);
    const std::string t = strprintf("%.6f", 10.0 + i / 30.0);
    write_bytes(dir / "depth" / (t + ".png"), encode_png_gray16(depth.data(), 8, 6));
    write_bytes(dir / "rgb" / (t + ".png"), encode_png_rgb8(rgb.data(), 8, 6));
    depth_list += t + " depth/" + t + ".png\n";
    rgb_list += t + " rgb/" + t + ".png\n";
  }
  for (int k = 0; k < 15; ++k)
    imu += strprintf("%.6f 0.1 0.2 0.3 0 9.81 0\n", 10.0 - 0.005 + k * 0.005);
  write_text(dir / "depth.txt", depth_list);
  write_text(dir / "rgb.txt", rgb_list);
  write_text(dir / "imu.txt", imu);
  write_text(
      dir / "intrinsics.json",
      R"({"width": 8, "height": 6, "fx": 5.5, "fy": 5.6, "cx": 3.5, "cy": 2.5, "depth_unit": 0.00025})");
  auto src = open_source(dir.string());
  const auto info = src->info();
  EXPECT_EQ(info.frame_count, 3);
  EXPECT_NEAR(info.fps, 30.0, 1e-3);
  EXPECT_FLOAT_EQ(info.depth_unit, 0.00025f);
  EXPECT_DOUBLE_EQ(info.intrinsics.fx, 5.5);
  EXPECT_TRUE(info.has_imu);
  std::vector<ImuSample> imu_out;
  DepthFrame f;
  ASSERT_EQ(src->read(f, imu_out, 0ms), ReadStatus::frame);
  EXPECT_EQ(f.depth[5], 1005);
  EXPECT_EQ(f.rgb[5], 5);
  EXPECT_EQ(imu_out.size(), 2u);  // samples at 9.995 and 10.000
  EXPECT_NEAR(imu_out[0].accel.y(), 9.81f, 1e-5);
  ASSERT_EQ(src->read(f, imu_out, 0ms), ReadStatus::frame);
  EXPECT_EQ(f.depth[0], 1010);
  EXPECT_EQ(f.sequence, 1u);
  EXPECT_EQ(imu_out.size(), 8u);
  ASSERT_EQ(src->read(f, imu_out, 0ms), ReadStatus::frame);
  EXPECT_EQ(src->read(f, imu_out, 0ms), ReadStatus::end);
}

TEST(TumSource, RealtimePacingFollowsTimestamps) {
  // Two tiny frames 0.4 s apart: decoding takes microseconds, so only pacing can delay them.
  const auto dir = scratch_dir();
  std::filesystem::create_directories(dir / "depth");
  const std::vector<uint16_t> depth(4 * 3, 1000);
  for (const char* t : {"1.000000", "1.400000"})
    write_bytes(dir / "depth" / (std::string(t) + ".png"), encode_png_gray16(depth.data(), 4, 3));
  write_text(dir / "depth.txt", "1.000000 depth/1.000000.png\n1.400000 depth/1.400000.png\n");
  write_text(dir / "intrinsics.json",
             R"({"width": 4, "height": 3, "fx": 4, "fy": 4, "cx": 2, "cy": 1.5})");
  auto src = open_source(dir.string(), /*realtime=*/true);
  DepthFrame f;
  std::vector<ImuSample> imu;
  ASSERT_EQ(src->read(f, imu, 1000ms), ReadStatus::frame);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(src->read(f, imu, 10ms), ReadStatus::timeout);  // not due for another ~390 ms
  ReadStatus s;
  while ((s = src->read(f, imu, 100ms)) == ReadStatus::timeout) {}
  ASSERT_EQ(s, ReadStatus::frame);
  EXPECT_EQ(f.sequence, 1u);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 380ms);
  EXPECT_EQ(src->read(f, imu, 100ms), ReadStatus::end);
}

TEST(TumSource, CorruptPngNamesFileAndOffset) {
  const auto dir = scratch_dir();
  std::filesystem::create_directories(dir / "depth");
  std::vector<uint16_t> depth(64 * 48, 1234);
  auto png = encode_png_gray16(depth.data(), 64, 48);
  png.resize(png.size() / 2);  // truncated
  write_bytes(dir / "depth" / "1.0.png", png);
  write_bytes(dir / "depth" / "2.0.png", {'n', 'o', 't', ' ', 'p', 'n', 'g', '!', 0, 0});
  write_text(dir / "depth.txt", "1.0 depth/1.0.png\n2.0 depth/2.0.png\n");
  write_text(
      dir / "intrinsics.json",
      R"({"width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 32, "cy": 24, "depth_unit": 0.001})");
  auto src = open_source(dir.string());
  DepthFrame f;
  std::vector<ImuSample> imu;
  std::string e = error_of([&] { src->read(f, imu, 0ms); });
  EXPECT_NE(e.find("1.0.png"), std::string::npos) << e;
  EXPECT_NE(e.find("byte offset"), std::string::npos) << e;
  e = error_of([&] { src->read(f, imu, 0ms); });
  EXPECT_NE(e.find("2.0.png: not a PNG file (bad signature at byte offset 0)"), std::string::npos)
      << e;
}

TEST(TumSource, AMissingFrameIsSkippedNotAFaultThatRestartsTheRecording) {
  const auto dir = scratch_dir();
  std::filesystem::create_directories(dir / "depth");
  std::vector<uint16_t> depth(8 * 6, 1000);
  std::string list;
  for (int i = 0; i < 4; ++i) {
    const std::string t = strprintf("%d.0", i + 1);
    write_bytes(dir / "depth" / (t + ".png"), encode_png_gray16(depth.data(), 8, 6));
    list += t + " depth/" + t + ".png\n";
  }
  write_text(dir / "depth.txt", list);
  write_text(
      dir / "intrinsics.json",
      R"({"width": 8, "height": 6, "fx": 5, "fy": 5, "cx": 4, "cy": 3, "depth_unit": 0.001})");
  std::filesystem::remove(dir / "depth" / "2.0.png");
  auto src = open_source(dir.string());
  DepthFrame f;
  std::vector<ImuSample> imu;
  std::vector<uint64_t> seen;
  ReadStatus s;
  while ((s = src->read(f, imu, 0ms)) == ReadStatus::frame) seen.push_back(f.sequence);
  // A fault here made the sensor thread reopen the folder at frame 0 and meet the gap again.
  EXPECT_EQ(s, ReadStatus::end);
  EXPECT_EQ(seen, (std::vector<uint64_t>{0, 2, 3}));
}

TEST(TumSource, ImpossibleIntrinsicsAreNamedErrors) {
  const auto dir = scratch_dir();
  std::filesystem::create_directories(dir / "depth");
  write_text(dir / "depth.txt", "1.0 depth/1.0.png\n");
  write_text(dir / "intrinsics.json",
             R"({"width": 8, "height": 6, "fx": 5, "fy": 5, "cx": 4, "cy": 3, "depth_scale": 0})");
  std::string e = error_of([&] { open_source(dir.string()); });
  EXPECT_NE(e.find("intrinsics.json: depth_scale must be a positive number"), std::string::npos)
      << e;
  write_text(
      dir / "intrinsics.json",
      R"({"width": 100000, "height": 100000, "fx": 5, "fy": 5, "cx": 4, "cy": 3, "depth_unit": 0.001})");
  e = error_of([&] { open_source(dir.string()); });
  EXPECT_NE(e.find("intrinsics.json: image size 100000x100000 outside 1..8192"), std::string::npos)
      << e;
}

TEST(TumSource, BadFoldersAreClearErrors) {
  const auto dir = scratch_dir();
  EXPECT_NE(error_of([&] { open_source(dir.string()); }).find("no depth images"),
            std::string::npos);
  write_text(dir / "depth.txt", "1.0\n");
  EXPECT_NE(error_of([&] { open_source(dir.string()); }).find("depth.txt:1"), std::string::npos);
  EXPECT_NE(error_of([&] { open_source((dir / "missing").string()); }).find("no such file"),
            std::string::npos);
}
