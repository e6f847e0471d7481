// The oracle: ground-truth classes and offsets in place of the network, on the real room.
// Clustering + geometric scoring + NMS must recover the annotated instances; AP50 under the
// benchmark protocol, through the submission files, has a floor that catches regressions.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "shared_data.hpp"
#include "hida/core/labels.hpp"
#include "hida/perception/perception.hpp"
#include "hida/perception/scannet_eval.hpp"

namespace fs = std::filesystem;
using namespace hida::perception;

TEST(Oracle, RealRoomInstancesAreRecovered) {
  HIDA_REQUIRE_SHARED_DATA("scannet_scene0000");
  const std::string scene_dir =
      std::string(HIDA_SHARED_DIR) + "/data/scannet_scene0000/scene0000_00";
  const hida::PointCloud room = read_cloud(scene_dir);
  Preprocessed pre = preprocess(room, {});
  const PointPredictions pred = predictions_from_labels(pre.cloud);
  const auto proposals = cluster_proposals(pre.cloud.xyz, pred);
  const auto scores = geometric_scores(pre.cloud.xyz, pred, proposals);
  Segmentation seg;
  seg.instances = select_instances(proposals, scores, pred);
  seg.cloud = std::move(pre.cloud);
  seg.cloud_index_of_map_point = std::move(pre.cloud_index_of_map_point);

  // In memory ...
  EvalScene scene;
  scene.name = "scene0000_00";
  scene.gt_ids = gt_ids_from_labels(room.semantic, room.instance);
  const auto masks = instance_vertices(seg);
  for (size_t k = 0; k < masks.size(); ++k)
    scene.predictions.push_back({std::to_string(k),
                                 hida::kClasses[seg.instances[k].class_index].nyu40_id,
                                 seg.instances[k].score, masks[k]});
  const EvalResult r = evaluate_instances({scene});
  std::printf("oracle on scene0000_00: %zu proposals, %zu instances, AP %.3f AP50 %.3f AP25 %.3f\n",
              proposals.size(), seg.instances.size(), r.ap, r.ap50, r.ap25);
  std::printf("%s", format_eval_table(r).c_str());
  EXPECT_GE(r.ap50, 0.75);  // measured 0.771

  // ... and through the benchmark's files, with the shared .npy layout as ground truth.
  const fs::path out = fs::path(HIDA_TEST_TMP) / "oracle_submission";
  fs::remove_all(out);
  write_submission(out.string(), "scene0000_00", seg, room.size());
  const EvalResult f = evaluate_instances(load_submission(out.string(), scene_dir));
  EXPECT_NEAR(f.ap, r.ap, 1e-5);  // scores are written with 6 decimals
  EXPECT_NEAR(f.ap50, r.ap50, 1e-5);

  // Exact offsets pile every instance onto one point, where PointGroup's 1000-neighbour cap
  // stops the BFS after the first 1000 points: large objects whose mesh is too sparse to
  // cluster in the original coordinates (sofa, bed, curtain) come out truncated. Without the
  // cap the same machinery must recover (nearly) everything.
  ClusterOptions uncapped;
  uncapped.max_neighbours = 1 << 30;
  const auto all = cluster_proposals(seg.cloud.xyz, pred, uncapped);
  Segmentation seg2 = seg;
  seg2.instances = select_instances(all, geometric_scores(seg.cloud.xyz, pred, all), pred);
  EvalScene scene2 = scene;
  scene2.predictions.clear();
  const auto masks2 = instance_vertices(seg2);
  for (size_t k = 0; k < masks2.size(); ++k)
    scene2.predictions.push_back({std::to_string(k),
                                  hida::kClasses[seg2.instances[k].class_index].nyu40_id,
                                  seg2.instances[k].score, masks2[k]});
  const EvalResult u = evaluate_instances({scene2});
  std::printf("oracle without the neighbour cap: %zu instances, AP %.3f AP50 %.3f AP25 %.3f\n",
              seg2.instances.size(), u.ap, u.ap50, u.ap25);
  std::printf("%s", format_eval_table(u).c_str());
  EXPECT_GE(u.ap50, 0.99);  // measured 1.000
}
