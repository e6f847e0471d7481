// segment() with the engine: a small random-weight DD-UNet (the nn module's test fixture) runs
// every stage on the real room; weights that are not a network are refused by name.
#include <gtest/gtest.h>

#include "shared_data.hpp"
#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "hida/perception/perception.hpp"
#include "hida/nn/nn.hpp"

using namespace hida::perception;

namespace {
std::string fixture(const std::string& name) {
  return std::string(HIDA_SOURCE_DIR) + "/tests/nn/fixtures/" + name;
}
}  // namespace

TEST(Network, EveryStageRunsOnTheRealRoom) {
  HIDA_REQUIRE_SHARED_DATA("scannet_scene0000");
  const hida::nn::Model model = hida::nn::Model::load(fixture("ddunet_tiny.safetensors"), 0);
  const hida::PointCloud room =
      read_cloud(std::string(HIDA_SHARED_DIR) + "/data/scannet_scene0000/scene0000_00");
  const Segmentation seg = segment(room, &model, hida::perception::Settings{});
  ASSERT_EQ(seg.cloud.semantic.size(), seg.cloud.size());
  for (int32_t id : seg.cloud.semantic) ASSERT_GE(hida::class_from_nyu40(id), 0);
  float last = 2.f;
  for (const hida::Instance& inst : seg.instances) {
    EXPECT_TRUE(hida::is_instance_class(inst.class_index));
    EXPECT_GT(inst.score, 0.09f);
    EXPECT_LE(inst.score, last);
    EXPECT_GT(inst.points.size(), 100u);
    last = inst.score;
  }
  EXPECT_GT(seg.timing.backbone_s, 0.0);
  std::printf(
      "tiny random DD-UNet on scene0000_00: %zu instances; PRE %.3f BB %.3f CL %.3f S&P %.3f s\n",
      seg.instances.size(), seg.timing.pre_s, seg.timing.backbone_s, seg.timing.cluster_s,
      seg.timing.score_nms_s);
  // An empty map gives an empty result; one voxel's worth of points, or NaNs among them, run
  // through every stage without a crash.
  EXPECT_TRUE(segment(hida::PointCloud{}, &model, hida::perception::Settings{}).instances.empty());
  hida::PointCloud one;
  for (int i = 0; i < 500; ++i) one.xyz.push_back({0.5f, 0.5f, 0.5f});
  one.xyz.push_back({NAN, 0, 0});
  const Segmentation tiny = segment(one, &model, hida::perception::Settings{});
  EXPECT_EQ(tiny.cloud.size(), 500u);
  EXPECT_EQ(tiny.cloud_index_of_map_point[500], -1);
}

TEST(Network, WeightsThatAreNotANetworkAreRefused) {
  EXPECT_THROW(hida::nn::Model::load(fixture("ops.safetensors"), 1), hida::Error);
}
