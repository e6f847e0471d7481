// HIDA's sparse-convolution inference engine: PointGroup's 7-level U-Net and HIDA's 5-level
// dual-decoder U-Net (DD-UNet S/L), their semantic and offset heads and ScoreNet, on the CPU.
//
// Weights come from a safetensors file written by models/convert.py; the network is built from
// the hyper-parameters in its metadata and every tensor's name, shape and dtype is checked.
// The maths is spconv 1.x's exactly (docs/network.md); the reference is
// models/reference/ (pure PyTorch).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>
#include <Eigen/Core>

namespace hida::nn {

struct PointOutputs {
  int n = 0;
  std::vector<float> semantic_logits;  // n x 20 row-major
  std::vector<float> offsets;          // n x 3  (metres, point -> instance centre)
  std::vector<float> features;         // n x m  (backbone features for ScoreNet)
};

class Model {
 public:
  // threads = 0: one per hardware core. Throws hida::Error naming the file and the tensor,
  // offset or metadata key that is wrong.
  static Model load(const std::string& safetensors_path, int threads = 0);

  std::string architecture() const;  // "ddunet-s", "ddunet-l", "pointgroup", ...
  int channels() const;              // m (width of `features`)
  // The clustering's ball-query radius on the original points for these weights (metadata
  // cluster_radius; when absent 1.5 voxels, PointGroup's 0.03 m at scale 50): see
  // perception::ClusterOptions and models/MODEL_CARD.md.
  float cluster_radius_m() const;
  // Per class, the instance score above which a named object was right at least 90 % of the
  // time on validation rooms (metadata certain_thresholds), and the lower score above which it
  // is said as "maybe" (maybe_thresholds): one per class, or empty when the file has none
  // (guidance::resolve_confidence then falls back to its default). See models/calibrate.py.
  const std::vector<float>& certain_thresholds() const;
  const std::vector<float>& maybe_thresholds() const;

  // PointGroup's test input path (network.md sec 1: mean-centred xyz, colour c/127.5 - 1,
  // scale 50, voxel = mean of its points, no augmentation), then backbone + heads. Outputs are
  // in the input's point order. rgb may be empty (taken as mid grey). Thread-safe (serialised).
  // The working memory (activations, rulebooks: over 100 MB for a room) stays with the model
  // and the next pass reuses it.
  PointOutputs forward(const std::vector<Eigen::Vector3f>& xyz,
                       const std::vector<std::array<uint8_t, 3>>& rgb) const;

  // ScoreNet (network.md sec 5, deterministic placement u1 = u2 = 0) on each cluster (point
  // indices into the forward input); returns one sigmoid score per cluster.
  std::vector<float> score_clusters(const PointOutputs&, const std::vector<Eigen::Vector3f>& xyz,
                                    const std::vector<std::vector<uint32_t>>& clusters) const;

  struct Impl;
  explicit Model(std::shared_ptr<Impl> impl);
  Impl& impl() const { return *impl_; }

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace hida::nn
