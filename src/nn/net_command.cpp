// `hida net`: run the engine on a cloud and write its per-point outputs as .npz, so anyone can
// compare it with another implementation (numpy.load reads the file).
#include <CLI/CLI.hpp>
#include <chrono>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/core/log.hpp"
#include "hida/core/point_cloud.hpp"
#include "hida/nn/nn.hpp"
#include "nn/npz.hpp"

namespace {

// A .ply (core reader) or an N x 6 .npy of x y z r g b (ScanNet's *_vert_all.npy).
void read_cloud(const std::string& path, std::vector<Eigen::Vector3f>& xyz,
                std::vector<std::array<uint8_t, 3>>& rgb) {
  if (path.size() > 4 && path.substr(path.size() - 4) == ".npy") {
    const hida::nn::NpyArray a = hida::nn::read_npy(path);
    if (a.shape.size() != 2 || (a.shape[1] != 3 && a.shape[1] != 6))
      hida::fail("%s: expected an N x 3 or N x 6 array (x y z [r g b])", path.c_str());
    const int64_t n = a.shape[0], c = a.shape[1];
    for (int64_t i = 0; i < n; ++i) {
      const float* p = &a.data[i * c];
      xyz.emplace_back(p[0], p[1], p[2]);
      if (c == 6) {
        std::array<uint8_t, 3> col;
        for (int k = 0; k < 3; ++k)
          col[k] = static_cast<uint8_t>(std::clamp(std::lround(p[3 + k]), 0l, 255l));
        rgb.push_back(col);
      }
    }
    return;
  }
  hida::PointCloud cloud = hida::read_ply(path);
  xyz = std::move(cloud.xyz);
  rgb = std::move(cloud.rgb);
}

int run(int argc, char** argv) {
  CLI::App app{"Run the sparse-conv network on a point cloud; write per-point outputs (.npz)"};
  std::string weights, cloud_path, out;
  bool features = false;
  int threads = 0;
  app.add_option("--weights", weights, "network weights (.safetensors from models/convert.py)")
      ->required();
  app.add_option("--cloud", cloud_path, "input cloud: .ply, or an N x 6 .npy (x y z r g b)")
      ->required();
  app.add_option("--out", out,
                 "output .npz: semantic_logits [N,20], offsets [N,3] (float32, "
                 "input order)")
      ->required();
  app.add_flag("--features", features, "also write features [N,m] (ScoreNet input)");
  app.add_option("--threads", threads, "worker threads (0 = one per core)");
  HIDA_CLI_PARSE(app, argc, argv);

  const hida::nn::Model model = hida::nn::Model::load(weights, threads);
  std::vector<Eigen::Vector3f> xyz;
  std::vector<std::array<uint8_t, 3>> rgb;
  read_cloud(cloud_path, xyz, rgb);
  if (xyz.empty()) hida::fail("%s: the cloud has no points", cloud_path.c_str());
  const auto t0 = std::chrono::steady_clock::now();
  const hida::nn::PointOutputs po = model.forward(xyz, rgb);
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int64_t n = po.n;
  std::vector<hida::nn::NpyArray> arrays = {
      {"semantic_logits",
       {n, static_cast<int64_t>(po.semantic_logits.size() / n)},
       po.semantic_logits},
      {"offsets", {n, 3}, po.offsets}};
  if (features) arrays.push_back({"features", {n, model.channels()}, po.features});
  hida::nn::write_npz(out, arrays);
  std::printf("%s: %lld points through %s in %.3f s -> %s\n", cloud_path.c_str(),
              static_cast<long long>(n), model.architecture().c_str(), dt, out.c_str());
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_command_net;
const hida::cli::Command hida_command_net = {
    "net", "run the sparse-conv network on a cloud, write per-point outputs (.npz)", &run};
