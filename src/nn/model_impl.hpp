// Model's private state, shared by model.cpp, the `hida net` command and the benchmark.
#pragma once

#include <mutex>

#include "hida/nn/nn.hpp"
#include "nn/network.hpp"

namespace hida::nn {

struct Model::Impl {
  Impl(Network n, int threads);
  // Input path into ws.levels[0] and the level-1 site features (see model.cpp).
  void prepare(const std::vector<Eigen::Vector3f>& xyz,
               const std::vector<std::array<uint8_t, 3>>& rgb, Matrix& features);

  Network net;
  ThreadPool pool;
  Workspace ws, score_ws;
  std::vector<Eigen::Vector3f> centred;
  std::mutex mu;  // forward/score_clusters share the workspaces
};

}  // namespace hida::nn
