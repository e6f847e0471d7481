// PointGroup clustering and test-time selection on point sets built to exercise each rule of
// network.md sec. 4 and 5.
#include <gtest/gtest.h>

#include <random>

#include "hida/core/error.hpp"
#include "hida/perception/perception.hpp"

using namespace hida::perception;

namespace {

constexpr int8_t kWall = 0, kCabinet = 2, kChair = 4, kDesk = 12;

struct Scene {
  std::vector<Eigen::Vector3f> xyz;
  PointPredictions pred;
  void add(const Eigen::Vector3f& p, int8_t cls,
           const Eigen::Vector3f& offset = Eigen::Vector3f::Zero()) {
    xyz.push_back(p);
    pred.class_index.push_back(cls);
    pred.offsets.push_back(offset);
  }
  // An n x n grid of points 2 cm apart in the z = 0 plane, offsets to its centre.
  void grid(const Eigen::Vector3f& corner, int n, int8_t cls, bool offsets_to_centre = true) {
    const Eigen::Vector3f centre = corner + Eigen::Vector3f(0.01f * (n - 1), 0.01f * (n - 1), 0);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const Eigen::Vector3f p = corner + Eigen::Vector3f(0.02f * i, 0.02f * j, 0);
        add(p, cls, offsets_to_centre ? Eigen::Vector3f(centre - p) : Eigen::Vector3f::Zero());
      }
  }
};

}  // namespace

TEST(Cluster, SeparateObjectsGiveOneProposalPerSetAndWallsNone) {
  Scene s;
  s.grid({0, 0, 0}, 10, kCabinet);  // 100 points
  s.grid({1, 0, 0}, 10, kChair);
  s.grid({0, 1, 0}, 10, kWall);
  const auto props = cluster_proposals(s.xyz, s.pred);
  ASSERT_EQ(props.size(), 4u);  // cabinet, chair (original), cabinet, chair (shifted)
  for (const auto& p : props) EXPECT_EQ(p.size(), 100u);
  EXPECT_EQ(s.pred.class_index[props[0][0]], kCabinet);
  EXPECT_EQ(s.pred.class_index[props[1][0]], kChair);
}

TEST(Cluster, TouchingObjectsOfDifferentClassesStaySeparateSmallOnesDrop) {
  Scene s;
  s.grid({0, 0, 0}, 10, kCabinet, false);
  s.grid({0.2f, 0, 0}, 10, kChair, false);  // 2 cm from the cabinet's last column
  s.grid({3, 0, 0}, 7, kChair, false);      // 49 points: below the 50-point minimum
  ClusterOptions opt;
  const auto props = cluster_proposals(s.xyz, s.pred, opt);
  ASSERT_EQ(props.size(), 4u);
  for (const auto& p : props) EXPECT_EQ(p.size(), 100u);
}

// The original points take the model's radius and the shifted ones their own: a cabinet whose
// two halves lie 6 cm apart (a hole in the map) is one object in the original set at 7.5 cm,
// while in the shifted set, offsets zero, the 3 cm ball keeps the halves apart.
TEST(Cluster, OriginalAndShiftedPointsUseTheirOwnRadius) {
  Scene s;
  s.grid({0, 0, 0}, 10, kCabinet, false);
  s.grid({0.24f, 0, 0}, 10, kCabinet, false);  // 6 cm from the first half's last column
  ClusterOptions opt;
  opt.radius_m = 0.075f;
  const auto props = cluster_proposals(s.xyz, s.pred, opt);
  ASSERT_EQ(props.size(), 3u);
  EXPECT_EQ(props[0].size(), 200u);  // original: one
  EXPECT_EQ(props[1].size(), 100u);  // shifted: two
  EXPECT_EQ(props[2].size(), 100u);
}

TEST(Cluster, RadiusIsStrict) {
  for (float spacing : {0.0299f, 0.0301f}) {
    Scene s;
    for (int i = 0; i < 60; ++i) s.add({spacing * i, 0, 0}, kCabinet);
    ClusterOptions opt;
    opt.threads = 1;
    const auto props = cluster_proposals(s.xyz, s.pred, opt);
    EXPECT_EQ(props.size(), spacing < 0.03f ? 2u : 0u) << spacing;
  }
}

TEST(Cluster, NeighbourCapKeepsTheFirstThousandInIndexOrder) {
  // Points 0..n-1: chairs piled at the origin; then 60 cabinets 2 cm away. Every cabinet's
  // first 1000 neighbours are chairs, so no cabinet reaches another: no cabinet proposal.
  // Without the cap the 60 cabinets would form one. Both neighbour-search paths (plain scan,
  // and merge for piles much larger than the cap).
  for (int chairs : {1000, 6000}) {
    Scene s;
    for (int i = 0; i < chairs; ++i) s.add({0, 0, 0}, kChair);
    for (int i = 0; i < 60; ++i) s.add({0.02f, 0, 0}, kCabinet);
    auto props = cluster_proposals(s.xyz, s.pred);
    ASSERT_EQ(props.size(), 2u) << chairs;
    EXPECT_EQ(props[0].size(), 1000u);  // later chairs see only the first 1000: never reached
    ClusterOptions uncapped;
    uncapped.max_neighbours = 1 << 30;
    uncapped.merge_centres_m = 0;  // the two piles, 2 cm apart, would also merge
    props = cluster_proposals(s.xyz, s.pred, uncapped);
    EXPECT_EQ(props.size(), 4u) << chairs;
  }
}

TEST(Cluster, ShiftedSetSeparatesTouchingObjectsOfOneClass) {
  Scene s;
  s.grid({0, 0, 0}, 12, kCabinet);
  s.grid({0.24f, 0, 0}, 12, kCabinet);  // touches the first
  const auto props = cluster_proposals(s.xyz, s.pred);
  ASSERT_EQ(props.size(), 3u);  // one merged (original), two piles (shifted)
  EXPECT_EQ(props[0].size(), 288u);
  const auto scores = geometric_scores(s.xyz, s.pred, props);
  EXPECT_NEAR(scores[1], 1.0f, 1e-4f);
  EXPECT_LT(scores[0], scores[1]);  // the merge is spread over two piles
  const auto inst = select_instances(props, scores, s.pred);
  ASSERT_EQ(inst.size(), 2u);  // the piles win; the merge overlaps each by IoU 0.5
  EXPECT_EQ(inst[0].points.size(), 144u);
  EXPECT_EQ(inst[0].class_index, kCabinet);
}

// A desk whose drawer pedestal the network calls cabinet, its offsets right: both per-class sets
// cut it into a desk and a cabinet; the merged set holds it whole under its majority class and,
// scored best, it is the one instance. A chair 41 cm from the desk's centre stays apart.
TEST(Cluster, FragmentsPiledAtOneCentreAreMergedUnderTheirMajorityClass) {
  Scene s;
  const Eigen::Vector3f centre(0.2f, 0.1f, 0.4f);
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 10; ++j) {
      const Eigen::Vector3f top(0.02f * i, 0.02f * j, 0.75f);
      s.add(top, kDesk, centre - top);
    }
  for (int i = 0; i < 8; ++i)
    for (int k = 0; k < 12; ++k) {
      const Eigen::Vector3f pedestal(0.02f * i, 0.19f,
                                     0.73f - 0.02f * k);  // under the top, 2 cm from it
      s.add(pedestal, kCabinet, centre - pedestal);
    }
  s.grid({0.5f, 0.1f, 0.4f}, 11, kChair);  // 121 points, centre (0.6, 0.2, 0.4)
  const auto props = cluster_proposals(s.xyz, s.pred);
  ASSERT_EQ(props.size(), 7u);  // desk, cabinet, chair in each per-class set, then the merged desk
  const std::vector<size_t> sizes{200, 96, 121, 200, 96, 121, 296};
  const std::vector<int8_t> classes{kDesk, kCabinet, kChair, kDesk, kCabinet, kChair, kDesk};
  for (size_t p = 0; p < props.size(); ++p) {
    EXPECT_EQ(props[p].size(), sizes[p]) << p;
    EXPECT_EQ(s.pred.class_index[props[p][0]], classes[p]) << p;
  }
  const auto inst = select_instances(props, {0.5f, 0.5f, 0.8f, 0.5f, 0.5f, 0.7f, 0.9f}, s.pred);
  ASSERT_EQ(inst.size(), 2u);  // the fragments overlap the merged desk by IoU > 0.3
  EXPECT_EQ(inst[0].class_index, kDesk);
  EXPECT_EQ(inst[0].points.size(), 296u);
  EXPECT_EQ(inst[1].class_index, kChair);

  ClusterOptions pointgroup;
  pointgroup.merge_centres_m = 0;
  EXPECT_EQ(cluster_proposals(s.xyz, s.pred, pointgroup).size(), 6u);
}

TEST(Select, ThresholdsAreStrictAndNmsKeepsTheBest) {
  Scene s;
  for (int i = 0; i < 400; ++i) s.add({0.01f * i, 0, 0}, kCabinet);
  auto ids = [](uint32_t b, uint32_t e) {
    std::vector<uint32_t> v;
    for (uint32_t i = b; i < e; ++i) v.push_back(i);
    return v;
  };
  // 0: 101 points, score 0.5; 1: 100 points (too small); 2: score exactly 0.09 (too low);
  // 3: IoU with 4 = 150 / 250 > 0.3 (suppressed by the better 4).
  const std::vector<std::vector<uint32_t>> props = {ids(0, 101),   ids(101, 201), ids(201, 400),
                                                    ids(150, 350), ids(200, 400), ids(137, 267)};
  // 5: [137, 267) vs 4: [200, 400): 67 / (130 + 200 - 67) = 0.25 (kept).
  const std::vector<float> scores = {0.5f, 0.9f, 0.09f, 0.7f, 0.8f, 0.6f};
  const auto inst = select_instances(props, scores, s.pred);
  ASSERT_EQ(inst.size(), 3u);
  EXPECT_FLOAT_EQ(inst[0].score, 0.8f);
  EXPECT_FLOAT_EQ(inst[1].score, 0.6f);
  EXPECT_FLOAT_EQ(inst[2].score, 0.5f);
  // An IoU of exactly 0.3 is not above the threshold.
  Scene t;
  for (int i = 0; i < 400; ++i) t.add({0.01f * i, 0, 0}, kCabinet);
  const std::vector<std::vector<uint32_t>> p2 = {ids(0, 130), ids(70, 200)};  // 60 / 200
  EXPECT_EQ(select_instances(p2, {0.9f, 0.8f}, t.pred).size(), 2u);
  const std::vector<std::vector<uint32_t>> p3 = {ids(0, 200), ids(0, 130)};  // 130 / 200
  EXPECT_EQ(select_instances(p3, {0.9f, 0.8f}, t.pred).size(), 1u);
}

TEST(Select, LabelCloudWritesNyu40AndInstanceIds) {
  hida::PointCloud cloud;
  PointPredictions pred;
  for (int i = 0; i < 4; ++i) {
    cloud.xyz.push_back(Eigen::Vector3f::Zero());
    pred.class_index.push_back(i < 2 ? kWall : kChair);
    pred.offsets.push_back(Eigen::Vector3f::Zero());
  }
  hida::Instance a{kChair, 0.9f, {2, 3}}, b{kChair, 0.5f, {3}};
  label_cloud(cloud, pred, {a, b});
  EXPECT_EQ(cloud.semantic, (std::vector<int32_t>{1, 1, 5, 5}));
  EXPECT_EQ(cloud.instance, (std::vector<int32_t>{0, 0, 1, 1}));  // the better instance wins
}

TEST(Cluster, BadPredictionsAreRefused) {
  Scene s;
  s.grid({0, 0, 0}, 10, kCabinet);
  s.pred.offsets[5] = Eigen::Vector3f(NAN, 0, 0);
  EXPECT_THROW(cluster_proposals(s.xyz, s.pred), hida::Error);
  s.pred.offsets.pop_back();
  EXPECT_THROW(cluster_proposals(s.xyz, s.pred), hida::Error);
  EXPECT_TRUE(cluster_proposals({}, {}).empty());
}

// PointGroup's ball query + BFS written the obvious way (every pair tested): the reference the
// fast search (cells, the dense-pile bound, the pile memo) must reproduce exactly.
std::vector<std::vector<uint32_t>> brute_force_clusters(const std::vector<Eigen::Vector3f>& pts,
                                                        const std::vector<int8_t>& cls, float r,
                                                        size_t cap, size_t min_points) {
  std::vector<uint32_t> cand;
  for (size_t i = 0; i < pts.size(); ++i)
    if (cls[i] >= 2) cand.push_back(uint32_t(i));
  std::vector<std::vector<uint32_t>> nbr(cand.size());
  for (size_t a = 0; a < cand.size(); ++a)
    for (size_t b = 0; b < cand.size() && nbr[a].size() < cap; ++b)
      if ((pts[cand[a]] - pts[cand[b]]).squaredNorm() < r * r) nbr[a].push_back(uint32_t(b));
  std::vector<std::vector<uint32_t>> out;
  std::vector<bool> seen(cand.size());
  for (size_t s = 0; s < cand.size(); ++s) {
    if (seen[s]) continue;
    seen[s] = true;
    std::vector<uint32_t> q{uint32_t(s)};
    for (size_t h = 0; h < q.size(); ++h)
      for (uint32_t j : nbr[q[h]])
        if (!seen[j] && cls[cand[j]] == cls[cand[q[h]]]) {
          seen[j] = true;
          q.push_back(j);
        }
    if (q.size() >= min_points) {
      for (uint32_t& k : q) k = cand[k];
      out.push_back(q);
    }
  }
  return out;
}

// For a scene with zero offsets: the proposals of the original points (the shifted set repeats
// them) and the brute-force reference's, each proposal's points sorted (BFS order differs).
std::pair<std::vector<std::vector<uint32_t>>, std::vector<std::vector<uint32_t>>>
original_set_against_brute_force(const Scene& s) {
  ClusterOptions opt;
  opt.threads = 1;
  opt.merge_centres_m = 0;  // PointGroup's two sets alone
  auto expected = brute_force_clusters(s.xyz, s.pred.class_index, opt.radius_m,
                                       size_t(opt.max_neighbours), size_t(opt.min_points));
  auto got = cluster_proposals(s.xyz, s.pred, opt);
  got.resize(got.size() / 2);
  for (auto* set : {&got, &expected})
    for (auto& c : *set) std::sort(c.begin(), c.end());
  return {got, expected};
}

TEST(Cluster, PilesOfShiftedPointsClusterExactlyAsTheBruteForceReference) {
  // Three classes shifted into piles of different tightness (exact, 3 mm, 2 cm spread), their
  // points interleaved in index order, as a trained network's offsets leave them.
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.f, 1.f);
  Scene s;
  const Eigen::Vector3f centres[3] = {{0, 0, 0}, {0.02f, 0, 0}, {0.5f, 0.3f, 0}};
  const float spread[3] = {0.f, 0.003f, 0.02f};
  const int8_t classes[3] = {kChair, kCabinet, kChair};
  for (int i = 0; i < 4500; ++i) {
    const int k = i % 3;
    const Eigen::Vector3f p(1 + 0.3f * noise(rng), 0.3f * noise(rng), 0.3f * noise(rng));
    const Eigen::Vector3f shifted =
        centres[k] + spread[k] * Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
    s.add(p, classes[k], shifted - p);
  }
  std::vector<Eigen::Vector3f> shifted(s.xyz.size());
  for (size_t i = 0; i < s.xyz.size(); ++i) shifted[i] = s.xyz[i] + s.pred.offsets[i];
  ClusterOptions opt;
  opt.threads = 1;
  opt.merge_centres_m = 0;  // PointGroup's two sets alone
  auto expected = brute_force_clusters(s.xyz, s.pred.class_index, opt.radius_m,
                                       size_t(opt.max_neighbours), size_t(opt.min_points));
  for (auto& c : brute_force_clusters(shifted, s.pred.class_index, opt.radius_m,
                                      size_t(opt.max_neighbours), size_t(opt.min_points)))
    expected.push_back(c);
  ASSERT_GE(expected.size(), 3u);  // the piles are found (the sparse originals are not)
  auto got = cluster_proposals(s.xyz, s.pred, opt);
  for (auto* set : {&got, &expected})
    for (auto& c : *set) std::sort(c.begin(), c.end());  // BFS order within a proposal differs
  ASSERT_EQ(got.size(), expected.size());
  for (size_t c = 0; c < got.size(); ++c) EXPECT_EQ(got[c], expected[c]) << "proposal " << c;
}

TEST(Cluster, APileDoesNotHideTheNeighboursOfAPointJustOutsideIt) {
  // 2000 cabinets piled in a 2 mm box, then chairs: C1 in the pile, C2 2.8-3.9 cm from it (in
  // the same search cells, outside the radius of most of the pile) and 60 chairs 2.2 cm above
  // C2. C2's own query must reach those chairs (it sees past the pile's first 1000, which are
  // out of its radius), even though C1's query just before it saw only the pile.
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  Scene s;
  for (int i = 0; i < 2000; ++i)
    s.add(
        Eigen::Vector3f(0.001f, 0.001f, 0.001f) + 0.002f * Eigen::Vector3f(u(rng), u(rng), u(rng)),
        kCabinet);
  s.add({0.002f, 0.002f, 0.002f}, kChair);
  s.add({0.0295f, 0.02f, 0.02f}, kChair);
  for (int i = 0; i < 60; ++i)
    s.add(
        Eigen::Vector3f(0.0295f, 0.02f, 0.042f) + 0.003f * Eigen::Vector3f(u(rng), u(rng), u(rng)),
        kChair);
  const auto [got, expected] = original_set_against_brute_force(s);
  ASSERT_EQ(expected.size(), 2u);
  EXPECT_EQ(expected[1].size(), 61u);  // C2 and the chairs above it
  EXPECT_EQ(got, expected);
}

TEST(Cluster, APileBehindSparseLowIndicesClustersExactlyAsTheBruteForceReference) {
  // The dense search scans its cells in blocks of ascending index, guessing each block's end
  // from how the points spread over the index span. Here that guess is wrong both ways: 3000
  // chairs spread through the search cells come first in index order, most of them outside any
  // one ball, then 2500 chairs piled within 4 mm, then 500 more spread ones.
  std::mt19937 rng(13);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  Scene s;
  auto spread = [&] { return Eigen::Vector3f(0.05f * u(rng), 0.05f * u(rng), 0.05f * u(rng)); };
  for (int i = 0; i < 3000; ++i) s.add(spread(), kChair);
  for (int i = 0; i < 2500; ++i)
    s.add(Eigen::Vector3f(0.01f, 0.01f, 0.01f) + 0.002f * Eigen::Vector3f(u(rng), u(rng), u(rng)),
          kChair);
  for (int i = 0; i < 500; ++i) s.add(spread(), kChair);
  const auto [got, expected] = original_set_against_brute_force(s);
  ASSERT_FALSE(expected.empty());
  EXPECT_LT(expected[0].size(), 6000u);  // the cap cuts the pile off from some of the spread points
  EXPECT_EQ(got, expected);
}
