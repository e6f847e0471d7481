#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/point_cloud.hpp"
#include "hida/core/pose.hpp"

using namespace hida;
namespace fs = std::filesystem;

static std::string tmp(const std::string& name) {
  fs::create_directories(HIDA_TEST_TMP);
  return std::string(HIDA_TEST_TMP) + "/" + name;
}

static PointCloud sample_cloud() {
  PointCloud c;
  for (int i = 0; i < 100; ++i) {
    c.xyz.emplace_back(i * 0.1f, -i * 0.2f, 1.5f);
    c.rgb.push_back({uint8_t(i), uint8_t(2 * i), 7});
    c.normals.emplace_back(0, 0, 1);
    c.semantic.push_back(i % 40);
    c.instance.push_back(i / 10);
  }
  return c;
}

TEST(Ply, BinaryRoundTripKeepsEveryArray) {
  const PointCloud c = sample_cloud();
  write_ply(tmp("a.ply"), c);
  const PointCloud r = read_ply(tmp("a.ply"));
  ASSERT_EQ(r.size(), c.size());
  EXPECT_EQ(r.xyz, c.xyz);
  EXPECT_EQ(r.rgb, c.rgb);
  EXPECT_EQ(r.normals, c.normals);
  EXPECT_EQ(r.semantic, c.semantic);
  EXPECT_EQ(r.instance, c.instance);
  EXPECT_TRUE(r.intensity.empty());
}

TEST(Ply, ReadsAsciiWithFacesAndScanNetNames) {
  std::ofstream(tmp("b.ply")) << "ply\nformat ascii 1.0\ncomment x\nelement vertex 2\n"
                                 "property float x\nproperty float y\nproperty float z\n"
                                 "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                                 "property uchar alpha\nproperty ushort label\n"
                                 "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                                 "1 2 3 10 20 30 255 5\n4 5 6 1 2 3 255 7\n3 0 1 1\n";
  const PointCloud r = read_ply(tmp("b.ply"));
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r.xyz[1], Eigen::Vector3f(4, 5, 6));
  EXPECT_EQ(r.rgb[0][1], 20);
  EXPECT_EQ(r.semantic[1], 7);
  EXPECT_TRUE(r.instance.empty());
}

TEST(Ply, TruncatedAndWrongFilesNameTheProblem) {
  write_ply(tmp("c.ply"), sample_cloud());
  const auto bytes = read_binary_file(tmp("c.ply"));
  {
    std::ofstream f(tmp("trunc.ply"), std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size() / 2));
  }
  try {
    read_ply(tmp("trunc.ply"));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("trunc.ply"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("too short"), std::string::npos) << e.what();
  }
  std::ofstream(tmp("magic.ply")) << "plx\n";
  EXPECT_THROW(read_ply(tmp("magic.ply")), Error);
  std::ofstream(tmp("hdr.ply")) << "ply\nformat binary_big_endian 1.0\nend_header\n";
  EXPECT_THROW(read_ply(tmp("hdr.ply")), Error);
  std::ofstream(tmp("huge.ply")) << "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
                                    "property float x\nproperty float y\nproperty float z\nend_header\n";
  EXPECT_THROW(read_ply(tmp("huge.ply")), Error);
  EXPECT_THROW(read_ply(tmp("does-not-exist.ply")), Error);
}

TEST(Trajectory, TumRoundTrip) {
  std::vector<Pose> poses(3);
  for (int i = 0; i < 3; ++i) {
    poses[i].timestamp = 1305031102.175304 + i;
    poses[i].world_from_sensor.linear() =
        Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
    poses[i].world_from_sensor.translation() = Eigen::Vector3d(i, 2 * i, -0.5);
  }
  write_tum_trajectory(tmp("t.txt"), poses);
  const auto r = read_tum_trajectory(tmp("t.txt"));
  ASSERT_EQ(r.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r[i].timestamp, poses[i].timestamp, 1e-6);
    EXPECT_TRUE(r[i].world_from_sensor.isApprox(poses[i].world_from_sensor, 1e-6));
  }
}

TEST(Trajectory, MalformedLineIsNamed) {
  std::ofstream(tmp("bad.txt")) << "# c\n1 2 3 4 0 0 0 1\n2 2 3 four 0 0 0 1\n";
  try {
    read_tum_trajectory(tmp("bad.txt"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt:3"), std::string::npos) << e.what();
  }
}

TEST(Files, FailedAtomicWriteLeavesTheOldFile) {
  write_text_file_atomically(tmp("keep.txt"), "old");
  EXPECT_THROW(write_file_atomically(tmp("keep.txt"), [](std::FILE*) { fail("disk full"); }), Error);
  EXPECT_EQ(read_text_file(tmp("keep.txt")), "old");
  for (const auto& e : fs::directory_iterator(HIDA_TEST_TMP))
    EXPECT_EQ(e.path().filename().string().find("keep.txt.tmp"), std::string::npos) << e.path();
  EXPECT_THROW(write_text_file_atomically("/nonexistent-dir/x.txt", "x"), Error);
}
