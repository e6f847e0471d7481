// Cloud readers on the shared real data (checked against an independent reader's figures) and
// on broken files.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "shared_data.hpp"
#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/perception/perception.hpp"
#include "perception/npy.hpp"
#include "perception/pcd.hpp"

namespace fs = std::filesystem;
using namespace hida::perception;

namespace {

const std::string kData = std::string(HIDA_SHARED_DIR) + "/data";

struct Stats {
  size_t finite = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), rgb = Eigen::Vector3d::Zero();
};

Stats stats(const hida::PointCloud& c) {
  Stats s;
  for (size_t i = 0; i < c.size(); ++i) {
    if (!c.xyz[i].allFinite()) continue;
    ++s.finite;
    s.mean += c.xyz[i].cast<double>();
    if (c.has_rgb()) s.rgb += Eigen::Vector3d(c.rgb[i][0], c.rgb[i][1], c.rgb[i][2]);
  }
  s.mean /= double(s.finite);
  s.rgb /= double(s.finite);
  return s;
}

}  // namespace

TEST(Readers, ScanNetNpyLayoutWithLabelsMatchesTheMmdetFixture) {
  HIDA_REQUIRE_SHARED_DATA("scannet_scene0000");
  const hida::PointCloud room =
      read_cloud(kData + "/scannet_scene0000/scene0000_00/scene0000_00_vert_all.npy");
  ASSERT_EQ(room.size(), 81369u);
  ASSERT_TRUE(room.has_labels());
  ASSERT_TRUE(room.has_rgb());
  // The fixture's 100 points are exact vertices of this file, with the same labels.
  const auto pts =
      hida::read_binary_file(kData + "/scannet_scene0000/mmdet3d_fixture/scene0000_00_points.bin");
  const auto sem = hida::read_binary_file(
      kData + "/scannet_scene0000/mmdet3d_fixture/scene0000_00_semantic_mask.bin");
  const auto ins = hida::read_binary_file(
      kData + "/scannet_scene0000/mmdet3d_fixture/scene0000_00_instance_mask.bin");
  ASSERT_EQ(pts.size(), 100u * 24);
  int found = 0;
  for (int k = 0; k < 100; ++k) {
    float v[6];
    int64_t s, in;
    std::memcpy(v, pts.data() + 24 * k, 24);
    std::memcpy(&s, sem.data() + 8 * k, 8);
    std::memcpy(&in, ins.data() + 8 * k, 8);
    for (size_t i = 0; i < room.size(); ++i)
      if (room.xyz[i] == Eigen::Vector3f(v[0], v[1], v[2])) {
        EXPECT_EQ(room.semantic[i], s);
        EXPECT_EQ(room.instance[i], in);
        EXPECT_EQ(room.rgb[i][0], uint8_t(v[3]));
        ++found;
        break;
      }
  }
  EXPECT_EQ(found, 100);
  EXPECT_EQ(scene_name(kData + "/scannet_scene0000/scene0000_00/scene0000_00_vert_all.npy"),
            "scene0000_00");
  EXPECT_EQ(scene_name("/x/scene0707_00_vh_clean_2.ply"), "scene0707_00");
}

TEST(Readers, PcdBinaryCompressedAndAsciiMatchOpen3d) {
  HIDA_REQUIRE_SHARED_DATA("pcl_clouds");
  // Figures from Open3D 0.16's reader on the same files.
  hida::PointCloud c = read_cloud(kData + "/pcl_clouds/table_scene_mug_stereo_textured.pcd");
  ASSERT_EQ(c.size(), 307200u);
  Stats s = stats(c);
  EXPECT_EQ(s.finite, 209280u);
  EXPECT_NEAR(s.mean.x(), 0.09523216, 1e-6);
  EXPECT_NEAR(s.mean.z(), 1.26472742, 1e-6);
  EXPECT_NEAR(s.rgb.x(), 169.414, 0.01);
  EXPECT_NEAR(s.rgb.z(), 116.116, 0.01);
  c = read_cloud(kData + "/pcl_clouds/sac_plane_test.pcd");
  ASSERT_EQ(c.size(), 3283u);
  s = stats(c);
  EXPECT_NEAR(s.mean.x(), 1.12620744, 1e-6);
  EXPECT_NEAR(s.mean.z(), -0.01331865, 1e-6);
  EXPECT_EQ(c.normals.size(), 3283u);
}

TEST(Readers, LabelledPlyRoundTrips) {
  fs::create_directories(HIDA_TEST_TMP);
  hida::PointCloud c;
  for (int i = 0; i < 10; ++i) {
    c.xyz.push_back({float(i), 0, 0});
    c.semantic.push_back(3);
    c.instance.push_back(i / 5 + 1);
  }
  const std::string path = std::string(HIDA_TEST_TMP) + "/labelled.ply";
  hida::write_ply(path, c);
  const hida::PointCloud back = read_cloud(path);
  EXPECT_EQ(back.xyz, c.xyz);
  EXPECT_EQ(back.instance, c.instance);
}

TEST(Readers, BrokenFilesAreNamedNeverTrusted) {
  HIDA_REQUIRE_SHARED_DATA("scannet_scene0000");
  // A valid version-1 header claiming 6 x 10^9 floats, and no data.
  const std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000, 6), }";
  std::string padded = std::string("\x93NUMPY\x01\x00", 8) + char(0x46) + char(0) + dict;
  padded += std::string(10 + 0x46 - padded.size(), ' ');
  padded.back() = '\n';
  const auto* d = reinterpret_cast<const uint8_t*>(padded.data());
  try {
    parse_npy(d, padded.size(), "huge.npy");
    FAIL();
  } catch (const hida::Error& e) {
    EXPECT_NE(std::string(e.what()).find("huge.npy"), std::string::npos);
  }
  EXPECT_THROW(parse_npy(d, 8, "short.npy"), hida::Error);
  std::string be = padded;
  be.replace(be.find("<f4"), 3, ">f4");
  EXPECT_THROW(parse_npy(reinterpret_cast<const uint8_t*>(be.data()), be.size(), "be.npy"),
               hida::Error);

  // A PCD header promising 10^9 points over 12 bytes, and a corrupt LZF block.
  std::string pcd =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000000000\nHEIGHT 1\n"
      "POINTS 1000000000\nDATA binary\n" +
      std::string(12, '\0');
  EXPECT_THROW(parse_pcd(reinterpret_cast<const uint8_t*>(pcd.data()), pcd.size(), "huge.pcd"),
               hida::Error);
  std::string lzf =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\n"
      "DATA binary_compressed\n";
  const uint32_t sizes[2] = {4, 24};
  lzf.append(reinterpret_cast<const char*>(sizes), 8);
  lzf += std::string("\xe0\xff\x10\x00", 4);  // a back-reference before the start
  EXPECT_THROW(parse_pcd(reinterpret_cast<const uint8_t*>(lzf.data()), lzf.size(), "lzf.pcd"),
               hida::Error);
  std::string ascii =
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5\n";
  EXPECT_THROW(parse_pcd(reinterpret_cast<const uint8_t*>(ascii.data()), ascii.size(), "a.pcd"),
               hida::Error);
  ascii =
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 nan\n";
  const hida::PointCloud two =
      parse_pcd(reinterpret_cast<const uint8_t*>(ascii.data()), ascii.size(), "a.pcd");
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two.xyz[0], Eigen::Vector3f(1, 2, 3));
  EXPECT_THROW(read_cloud("/nonexistent/cloud.ply"), hida::Error);
  EXPECT_THROW(read_cloud(kData + "/scannet_scene0000/PROVENANCE.md"), hida::Error);
}
