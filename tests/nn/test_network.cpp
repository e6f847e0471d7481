// Whole networks against the PyTorch reference (fixtures/*_tiny*): DD-UNet (5 levels) and
// PointGroup (7 levels) with random weights and BatchNorm statistics on a synthetic room wider
// than 2.56 m (odd grid sizes below level 1), outputs in point order, ScoreNet scores.
#include "fixture.hpp"
#include "hida/core/error.hpp"
#include "hida/nn/nn.hpp"
#include "nn/kernels.hpp"

namespace hida::nn {
namespace {

using test::fixture;
using test::relative_error;
using test::tensor;

struct Scene {
  std::vector<Eigen::Vector3f> xyz;
  std::vector<std::array<uint8_t, 3>> rgb;
  std::vector<std::vector<uint32_t>> clusters;
};

Scene read_scene(const SafeTensors& io) {
  Scene s;
  const auto xyz = tensor(io, "xyz"), rgb = tensor(io, "rgb");
  for (size_t i = 0; i < xyz.size(); i += 3) {
    s.xyz.emplace_back(xyz[i], xyz[i + 1], xyz[i + 2]);
    s.rgb.push_back({uint8_t(rgb[i]), uint8_t(rgb[i + 1]), uint8_t(rgb[i + 2])});
  }
  const auto points = tensor(io, "cluster_points"), lengths = tensor(io, "cluster_lengths");
  size_t k = 0;
  for (float len : lengths) {
    s.clusters.emplace_back();
    for (int i = 0; i < int(len); ++i) s.clusters.back().push_back(uint32_t(points[k++]));
  }
  return s;
}

void expect_matches_reference(const std::string& name, const std::string& arch) {
  const SafeTensors io = SafeTensors::read(fixture(name + "_io.safetensors"));
  const Scene s = read_scene(io);
  const Isa saved = active_isa();
  for (Isa isa : {Isa::scalar, Isa::avx2, Isa::avx512}) {
    if (isa > best_isa()) continue;
    set_isa(isa);
    SCOPED_TRACE(isa_name(isa));
    for (int threads : {1, 2}) {
      const Model model = Model::load(fixture(name + ".safetensors"), threads);
      EXPECT_EQ(model.architecture(), arch);
      for (int rep = 0; rep < 2; ++rep) {  // the second pass runs on the warmed-up workspace
        const PointOutputs po = model.forward(s.xyz, s.rgb);
        ASSERT_EQ(po.n, static_cast<int>(s.xyz.size()));
        EXPECT_LT(relative_error(po.semantic_logits, tensor(io, "semantic_logits")), 1e-4);
        EXPECT_LT(relative_error(po.offsets, tensor(io, "offsets")), 1e-4);
        EXPECT_LT(relative_error(po.features, tensor(io, "features")), 1e-4);
        EXPECT_LT(relative_error(model.score_clusters(po, s.xyz, s.clusters), tensor(io, "scores")),
                  1e-4);
      }
    }
  }
  set_isa(saved);
}

TEST(NnNetwork, DualDecoderUNetMatchesPyTorchReference) {
  expect_matches_reference("ddunet_tiny", "ddunet-m3-l5");
}

TEST(NnNetwork, PointGroupSevenLevelsMatchesPyTorchReference) {
  expect_matches_reference("pointgroup_tiny", "pointgroup-m2-l7");
}

TEST(NnNetwork, OutputsDoNotDependOnPointOrderBeyondPermutation) {
  const SafeTensors io = SafeTensors::read(fixture("ddunet_tiny_io.safetensors"));
  Scene s = read_scene(io);
  const Model model = Model::load(fixture("ddunet_tiny.safetensors"), 2);
  const PointOutputs a = model.forward(s.xyz, s.rgb);
  std::reverse(s.xyz.begin(), s.xyz.end());
  std::reverse(s.rgb.begin(), s.rgb.end());
  const PointOutputs b = model.forward(s.xyz, s.rgb);
  const int n = a.n;
  std::vector<float> back;
  for (int i = n - 1; i >= 0; --i)
    back.insert(back.end(), b.semantic_logits.begin() + i * 20,
                b.semantic_logits.begin() + (i + 1) * 20);
  EXPECT_LT(relative_error(back, a.semantic_logits), 1e-5);
}

TEST(NnNetwork, RejectsBadInput) {
  const Model model = Model::load(fixture("ddunet_tiny.safetensors"), 1);
  std::vector<Eigen::Vector3f> xyz = {{0, 0, 0}, {1, 1, 1}};
  EXPECT_THROW(model.forward(xyz, {{1, 2, 3}}), hida::Error);
  xyz[1].x() = NAN;
  EXPECT_THROW(model.forward(xyz, {}), hida::Error);
  EXPECT_EQ(model.forward({}, {}).n, 0);
  xyz[1].x() = 1;
  const PointOutputs po = model.forward(xyz, {});
  EXPECT_THROW(model.score_clusters(po, xyz, {{0, 5}}), hida::Error);
  EXPECT_THROW(model.score_clusters(po, xyz, {{}}), hida::Error);
}

}  // namespace
}  // namespace hida::nn
