// The whole pipeline: pre-processing, network, clustering, ScoreNet + NMS, each timed.
#include <chrono>

#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "hida/core/log.hpp"
#include "hida/perception/perception.hpp"
#include "hida/nn/nn.hpp"

namespace hida::perception {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The network's outputs as per-point class + offset, checked against the cloud they came from
// (a model for another architecture or with corrupt weights must fail here, not later).
PointPredictions predictions_from(const nn::PointOutputs& out, size_t n, const nn::Model& model) {
  if (size_t(out.n) != n || out.semantic_logits.size() != n * kNumClasses ||
      out.offsets.size() != n * 3)
    fail(
        "perception: model '%s' returned %d points, %zu logits, %zu offsets for %zu input points (expected %d classes)",
        model.architecture().c_str(), out.n, out.semantic_logits.size(), out.offsets.size(), n,
        kNumClasses);
  PointPredictions p;
  p.class_index.resize(n);
  p.offsets.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const float* l = out.semantic_logits.data() + i * kNumClasses;
    int best = 0;
    for (int c = 1; c < kNumClasses; ++c)
      if (l[c] > l[best]) best = c;
    if (!std::isfinite(l[best]))
      fail("perception: model '%s' produced non-finite logits at point %zu",
           model.architecture().c_str(), i);
    p.class_index[i] = int8_t(best);
    p.offsets[i] =
        Eigen::Vector3f(out.offsets[3 * i], out.offsets[3 * i + 1], out.offsets[3 * i + 2]);
    if (!p.offsets[i].allFinite())
      fail("perception: model '%s' produced a non-finite offset at point %zu",
           model.architecture().c_str(), i);
  }
  return p;
}

}  // namespace

Segmentation segment(const PointCloud& map, const nn::Model* model, const Settings& settings,
                     const Eigen::Vector3d* gravity_in_map) {
  Segmentation seg;
  auto t0 = std::chrono::steady_clock::now();
  Preprocessed pre = preprocess(map, settings.preprocess, gravity_in_map);
  seg.cloud = std::move(pre.cloud);
  seg.floor_from_map = pre.floor_from_map;
  seg.cloud_index_of_map_point = std::move(pre.cloud_index_of_map_point);
  seg.timing.pre_s = seconds_since(t0);
  if (!model) {
    if (!seg.cloud.has_labels()) {
      seg.cloud.semantic.assign(seg.cloud.size(), 0);
      seg.cloud.instance.assign(seg.cloud.size(), 0);
    }
    return seg;
  }
  const size_t n = seg.cloud.size();
  if (n == 0) {
    log::warn("perception: nothing left after pre-processing; no instances");
    return seg;
  }
  t0 = std::chrono::steady_clock::now();
  nn::PointOutputs out = model->forward(seg.cloud.xyz, seg.cloud.rgb);
  const PointPredictions pred = predictions_from(out, n, *model);
  // From here only ScoreNet's input features are needed: the raw logits and offsets are freed
  // before clustering. The network's working memory stays with the model: the next scan
  // reuses it instead of paying a page fault for every 4 kB of it again.
  std::vector<float>().swap(out.semantic_logits);
  std::vector<float>().swap(out.offsets);
  seg.timing.backbone_s = seconds_since(t0);

  t0 = std::chrono::steady_clock::now();
  ClusterOptions copt;
  copt.radius_m = model->cluster_radius_m();
  copt.threads = settings.threads;
  const auto proposals = cluster_proposals(seg.cloud.xyz, pred, copt);
  seg.timing.cluster_s = seconds_since(t0);

  t0 = std::chrono::steady_clock::now();
  const std::vector<float> scores = proposals.empty()
                                        ? std::vector<float>{}
                                        : model->score_clusters(out, seg.cloud.xyz, proposals);
  if (scores.size() != proposals.size())
    fail("perception: model '%s' scored %zu of %zu proposals", model->architecture().c_str(),
         scores.size(), proposals.size());
  seg.instances = select_instances(proposals, scores, pred);
  label_cloud(seg.cloud, pred, seg.instances);
  seg.timing.score_nms_s = seconds_since(t0);
  log::info("perception: %zu points, %zu proposals, %zu instances", n, proposals.size(),
            seg.instances.size());
  return seg;
}

}  // namespace hida::perception
