// Pre-processing: downsampling bounds, outlier removal, floor levelling with and without
// gravity, and the bad inputs a map can bring (empty, one voxel, NaN, millions of points).
#include <numbers>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "shared_data.hpp"
#include "hida/core/error.hpp"
#include "hida/perception/perception.hpp"

using namespace hida::perception;

namespace {

// A 4 x 4 m floor sampled every 2 cm, a 1 x 1 x 0.8 m box on it, and a 3 m wall along y = 2:
// the floor is the lowest large plane.
hida::PointCloud room() {
  hida::PointCloud c;
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 200; ++j) c.xyz.push_back({-2 + 0.02f * i, -2 + 0.02f * j, 0});
  for (int i = 0; i < 50; ++i)
    for (int j = 0; j < 50; ++j) c.xyz.push_back({0.02f * i, 0.02f * j, 0.8f});
  for (int i = 0; i < 200; ++i)
    for (int k = 0; k < 150; ++k) c.xyz.push_back({-2 + 0.02f * i, 2, 0.02f * k});
  return c;
}

hida::PointCloud transformed(const hida::PointCloud& c, const Eigen::Isometry3f& T) {
  hida::PointCloud out = c;
  for (auto& p : out.xyz) p = T * p;
  return out;
}

// Height of the input's floor points after levelling (the first 200 x 200 points).
void expect_floor_at_zero(const Preprocessed& pre, size_t floor_points) {
  double worst = 0;
  for (size_t i = 0; i < floor_points; ++i) {
    const int32_t c = pre.cloud_index_of_map_point[i];
    ASSERT_GE(c, 0);
    worst = std::max(worst, std::abs(double(pre.cloud.xyz[size_t(c)].z())));
  }
  EXPECT_LT(worst, 0.005);
}

}  // namespace

TEST(Preprocess, TiltedFloorIsLevelled) {
  const hida::PointCloud r = room();
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = Eigen::AngleAxisf(0.17f, Eigen::Vector3f(1, 0.3f, 0).normalized())
                   .toRotationMatrix();  // ~10 deg
  T.translation() = Eigen::Vector3f(0.5f, -0.2f, 1.4f);
  const Preprocessed pre = preprocess(transformed(r, T), {});
  EXPECT_TRUE(pre.floor_found);
  expect_floor_at_zero(pre, 200 * 200);
  // The box top comes out 0.8 m up.
  const int32_t top = pre.cloud_index_of_map_point[200 * 200];
  EXPECT_NEAR(pre.cloud.xyz[size_t(top)].z(), 0.8, 0.005);
}

TEST(Preprocess, GravityDecidesUpWhenTheMapIsOnItsSide) {
  // A camera-frame map: y down. Without gravity the wall would look like the floor.
  const hida::PointCloud r = room();
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = Eigen::AngleAxisf(float(std::numbers::pi / 2), Eigen::Vector3f::UnitX())
                   .toRotationMatrix();  // z -> y
  const hida::PointCloud sideways = transformed(r, T);
  const Eigen::Vector3d gravity = (T.linear() * Eigen::Vector3f(0, 0, -9.81f)).cast<double>();
  const Preprocessed pre = preprocess(sideways, {}, &gravity);
  EXPECT_TRUE(pre.floor_found);
  expect_floor_at_zero(pre, 200 * 200);
}

TEST(Preprocess, DownsamplesEvenlyToTheLimitAndMapsEveryPoint) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 5);
  hida::PointCloud c;
  for (int i = 0; i < 300000; ++i)
    c.xyz.push_back({u(rng), u(rng), 0.1f * std::floor(u(rng))});  // five layers
  PreprocessOptions opt;
  opt.max_points = 100000;
  const Preprocessed pre = preprocess(c, opt);
  EXPECT_LE(pre.cloud.size(), 100000u);
  EXPECT_GT(pre.cloud.size(), 60000u);  // "evenly": close to the limit, not far below
  // Every input point maps to a point of its own neighbourhood.
  for (size_t i = 0; i < c.size(); i += 97) {
    const int32_t k = pre.cloud_index_of_map_point[i];
    ASSERT_GE(k, 0);
    const Eigen::Vector3f back =
        pre.floor_from_map.cast<float>().inverse() * pre.cloud.xyz[size_t(k)];
    EXPECT_LT((back - c.xyz[i]).norm(), 0.05f);
  }
}

TEST(Preprocess, IsolatedPointsAreRemovedSurfacesKept) {
  hida::PointCloud c = room();
  const size_t n = c.size();
  c.xyz.push_back({5, 5, 1});  // a stray return, 3 m from anything
  c.xyz.push_back({-3, 0.5f, 2});
  const Preprocessed pre = preprocess(c, {});
  EXPECT_EQ(pre.cloud_index_of_map_point[n], -1);
  EXPECT_EQ(pre.cloud_index_of_map_point[n + 1], -1);
  EXPECT_EQ(pre.cloud.size(), n);
}

TEST(Preprocess, BadInputGivesEmptyOrCleanResults) {
  // Empty.
  Preprocessed pre = preprocess(hida::PointCloud{}, {});
  EXPECT_TRUE(pre.cloud.empty());
  // All points in one voxel: kept (they are each other's neighbours), no floor plane, no crash.
  hida::PointCloud one;
  for (int i = 0; i < 1000; ++i) one.xyz.push_back({1.0f, 2.0f, 0.5f});
  pre = preprocess(one, {});
  EXPECT_EQ(pre.cloud.size(), 1000u);
  EXPECT_NEAR(pre.cloud.xyz[0].z(), 0.0, 1e-6);
  // NaN and absurd coordinates are dropped, the rest kept.
  hida::PointCloud r = room();
  const size_t n = r.size();
  r.xyz.push_back({NAN, 0, 0});
  r.xyz.push_back({0, INFINITY, 0});
  r.xyz.push_back({1e30f, 0, 0});
  pre = preprocess(r, {});
  EXPECT_EQ(pre.cloud.size(), n);
  EXPECT_EQ(pre.cloud_index_of_map_point[n], -1);
  for (const auto& p : pre.cloud.xyz) ASSERT_TRUE(p.allFinite());
  // Inconsistent optional arrays are refused by name.
  r.rgb.resize(3);
  EXPECT_THROW(preprocess(r, {}), hida::Error);
}

TEST(Preprocess, FiveMillionPointsComeDownToTheLimit) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-4, 4), h(0, 2.5f);
  hida::PointCloud c;
  c.xyz.reserve(5000000);
  for (int i = 0; i < 4000000; ++i) c.xyz.push_back({u(rng), u(rng), 0});
  for (int i = 0; i < 1000000; ++i) c.xyz.push_back({4, u(rng), h(rng)});
  const Preprocessed pre = preprocess(c, {});
  EXPECT_LE(pre.cloud.size(), 200000u);
  EXPECT_GT(pre.cloud.size(), 100000u);
  EXPECT_TRUE(pre.floor_found);
}

TEST(Segment, GeometryOnlyLevelsTheRealRoomAndKeepsItsLabels) {
  HIDA_REQUIRE_SHARED_DATA("scannet_scene0000");
  const hida::PointCloud room =
      read_cloud(std::string(HIDA_SHARED_DIR) + "/data/scannet_scene0000/scene0000_00");
  const Segmentation seg = segment(room, nullptr, hida::perception::Settings{});
  EXPECT_TRUE(seg.instances.empty());
  ASSERT_EQ(seg.cloud_index_of_map_point.size(), room.size());
  EXPECT_GT(seg.cloud.size(), room.size() * 99 / 100);
  ASSERT_TRUE(seg.cloud.has_labels());
  // NYU40 floor (2) points lie as close to z = 0 as in ScanNet's own axis alignment (the
  // reconstructed floor is warped by a few centimetres, so this is the reference to meet).
  auto abs_floor_z = [](const hida::PointCloud& c) {
    std::vector<float> z;
    for (size_t i = 0; i < c.size(); ++i)
      if (c.semantic[i] == 2) z.push_back(std::abs(c.xyz[i].z()));
    std::sort(z.begin(), z.end());
    return z;
  };
  const auto ours = abs_floor_z(seg.cloud), scannet = abs_floor_z(room);
  ASSERT_GT(ours.size(), 9000u);
  EXPECT_LT(ours[ours.size() / 2], scannet[scannet.size() / 2] + 0.005f);
  EXPECT_LT(ours[ours.size() * 9 / 10], scannet[scannet.size() * 9 / 10] + 0.005f);
  EXPECT_GT(seg.timing.pre_s, 0.0);
}
