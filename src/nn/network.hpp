// The networks: PointGroup's U-Net (one decoder) and HIDA's DD-UNet (two decoders), built from
// a safetensors file's metadata and weights, and their forward passes on the engine's ops.
#pragma once

#include <string>
#include <vector>

#include "nn/engine.hpp"
#include "nn/safetensors.hpp"

namespace hida::nn {

// Pre-activation residual block, BatchNorms folded: conv1 carries conv_branch.3 as its bias
// (no nonlinearity between them), so a block is BN1-ReLU (a pass), conv1 (+bias, ReLU),
// conv2 (+shortcut, + whatever the consumer fuses into its epilogue).
struct ResBlock {
  int cin = 0, cout = 0;
  Affine bn1;
  ConvWeights conv1, conv2;
  std::vector<float> shortcut;  // i_branch.0 [cin][cout]; empty = identity
};

struct Decoder {               // one decoder's part of a level
  Affine bn;                   // deconv.0 (applied to the coarse decoder output)
  ConvWeights up;              // deconv.2, inverse conv C_{l+1} -> C_l
  std::vector<ResBlock> tail;  // blocks_tail: [2C -> C, C -> C, ...]
};

struct UNetLevel {
  int channels = 0;
  std::vector<ResBlock> blocks;
  Affine down_bn;                 // conv.0
  ConvWeights down;               // conv.2, strided C_l -> C_{l+1}
  std::vector<Decoder> decoders;  // empty at the deepest level
};

struct UNet {
  std::vector<UNetLevel> levels;
  int decoders = 1;
};

struct Network {
  std::string architecture;  // "pointgroup" | "ddunet"
  int m = 0, levels = 0, in_channels = 0, classes = 0, block_reps = 0;
  int semantic_decoder = 0, offset_decoder = 0, score_decoder = 0;
  float bn_eps = 1e-4f, input_scale = 50.f;
  float cluster_radius = 0.03f;  // metres: the ball-query radius on the original points
  // Per-class instance scores above which guidance names an object as certain / as "maybe"
  // (metadata certain_thresholds, maybe_thresholds); empty when the file has none.
  std::vector<float> certain_thresholds, maybe_thresholds;
  bool use_coords = true;
  ConvWeights input_conv;
  UNet unet;
  std::vector<Affine> output_layers;                    // per decoder
  std::vector<float> linear_w, linear_b;                // [m][classes]
  std::vector<float> offset_w, offset_b;                // [m][m], offset.1 folded in
  std::vector<float> offset_linear_w, offset_linear_b;  // [m][3]
  UNet score_unet;
  Affine score_output;
  std::vector<float> score_w, score_b;  // [m][1]

  static Network load(const SafeTensors& st);
  std::string display_name() const;  // "ddunet-s", "pointgroup", ...
};

// One conv's measurement, for the benchmark.
struct ConvRecord {
  int level = 0;
  const char* kind = "";  // "subm", "down", "up", "input"
  int cin = 0, cout = 0;
  size_t pairs = 0;
  double seconds = 0;      // wall
  double cpu_seconds = 0;  // CPU time of all threads (the work, on a shared machine)
};

struct Profile {
  std::vector<ConvRecord> convs;
  double voxelise_s = 0, rulebook_s = 0, heads_s = 0, total_s = 0;
  std::vector<double> level_s, level_cpu_s;  // wall / CPU time in convs and passes per level
};

// Everything a forward pass reuses between calls: levels, rulebooks, arena, scratch.
struct Workspace {
  std::vector<Level> levels;
  Arena arena;
  std::vector<int32_t> point_coords, point_site;
  std::vector<uint64_t> sort_scratch;
  Profile* profile = nullptr;  // set by the benchmark
};

struct VoxelOutputs {  // per-site results at level 1
  Matrix logits, offsets, features;
};

// The backbone and heads on an already voxelised level 1 (ws.levels[0] with coords/keys set,
// features n x in_channels). Builds the remaining levels and rulebooks.
VoxelOutputs run_backbone(const Network& net, Workspace& ws, const Matrix& features,
                          ThreadPool& pool);

// ScoreNet on voxelised clusters (level 0 of ws holds the 14^3 batch, batch = cluster id);
// returns the pooled sigmoid score per cluster.
std::vector<float> run_score(const Network& net, Workspace& ws, const Matrix& features,
                             int clusters, ThreadPool& pool);

}  // namespace hida::nn
