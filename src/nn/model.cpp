// hida::nn::Model: the public face of the engine (input path, forward, ScoreNet).
#include <cmath>
#include <mutex>

#include "hida/core/settings.hpp"
#include "hida/core/error.hpp"
#include "hida/nn/nn.hpp"
#include "nn/model_impl.hpp"

namespace hida::nn {

Model::Model(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

Model Model::load(const std::string& path, int threads) {
  // The one cap for every caller (hida net, segment, the daemon): an absurd count once started
  // threads until the process aborted.
  if (threads < 0 || threads > kMaxThreads)
    fail("threads must be in [0, %d] (0 = one per core), got %d", kMaxThreads, threads);
  const SafeTensors st = SafeTensors::read(path);
  return Model(std::make_shared<Impl>(Network::load(st), threads));
}

std::string Model::architecture() const { return impl_->net.display_name(); }
int Model::channels() const { return impl_->net.m; }
float Model::cluster_radius_m() const { return impl_->net.cluster_radius; }
const std::vector<float>& Model::certain_thresholds() const {
  return impl_->net.certain_thresholds;
}
const std::vector<float>& Model::maybe_thresholds() const { return impl_->net.maybe_thresholds; }

Model::Impl::Impl(Network n, int threads) : net(std::move(n)), pool(threads) {}

// PointGroup's test path: xyz_middle = xyz - mean (mean in double, result float32); voxel
// v = trunc(scale * xyz_middle - min) computed in double; features [rgb/127.5 - 1, xyz_middle].
void Model::Impl::prepare(const std::vector<Eigen::Vector3f>& xyz,
                          const std::vector<std::array<uint8_t, 3>>& rgb, Matrix& features) {
  const int n = static_cast<int>(xyz.size());
  double mean[3] = {0, 0, 0};
  for (const auto& p : xyz)
    for (int a = 0; a < 3; ++a) mean[a] += p[a];
  for (double& m : mean) m /= n;
  centred.resize(n);
  double lo[3] = {INFINITY, INFINITY, INFINITY};
  for (int i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(xyz[i][a])) fail("point %d has a non-finite coordinate", i);
      centred[i][a] = static_cast<float>(double(xyz[i][a]) - mean[a]);
      lo[a] = std::min(lo[a], double(centred[i][a]) * net.input_scale);
    }
  }
  ws.point_coords.resize(static_cast<size_t>(n) * 4);
  std::array<int, 3> shape = {128, 128, 128};  // full_scale[0]
  for (int i = 0; i < n; ++i) {
    int32_t* c = &ws.point_coords[static_cast<size_t>(i) * 4];
    c[0] = 0;
    for (int a = 0; a < 3; ++a) {
      const double v = double(centred[i][a]) * net.input_scale - lo[a];
      if (v >= 60000) fail("the cloud spans more than %.0f m; not a room", 60000 / net.input_scale);
      c[a + 1] = static_cast<int32_t>(v);
      shape[a] = std::max(shape[a], c[a + 1] + 1);
    }
  }
  if (ws.levels.empty()) ws.levels.resize(1);
  voxelise(ws.point_coords.data(), n, shape, 1, ws.levels[0], ws.point_site, ws.sort_scratch);
  features = make_matrix(ws.arena, ws.levels[0].n, net.in_channels);
  const size_t mark = ws.arena.mark();  // the per-point features are gone once averaged
  Matrix pf = make_matrix(ws.arena, n, net.in_channels);
  for (int i = 0; i < n; ++i) {
    float* f = pf.row(i);
    for (int a = 0; a < 3; ++a)
      f[a] = rgb.empty() ? 0.f : static_cast<float>(rgb[i][a]) / 127.5f - 1.f;
    if (net.use_coords)
      for (int a = 0; a < 3; ++a) f[3 + a] = centred[i][a];
  }
  site_means(pf, ws.point_site, features);
  ws.arena.release(mark);
}

PointOutputs Model::forward(const std::vector<Eigen::Vector3f>& xyz,
                            const std::vector<std::array<uint8_t, 3>>& rgb) const {
  if (!rgb.empty() && rgb.size() != xyz.size())
    fail("forward: %zu colours for %zu points", rgb.size(), xyz.size());
  PointOutputs out;
  out.n = static_cast<int>(xyz.size());
  if (xyz.empty()) return out;
  Impl& im = *impl_;
  std::lock_guard<std::mutex> lock(im.mu);
  im.ws.arena.reset();
  Matrix features;
  im.prepare(xyz, rgb, features);
  const VoxelOutputs vo = run_backbone(im.net, im.ws, features, im.pool);
  auto gather = [&](const Matrix& v, std::vector<float>& dst) {
    dst.resize(static_cast<size_t>(out.n) * v.cols);
    for (int i = 0; i < out.n; ++i) {
      const float* s = v.row(im.ws.point_site[i]);
      std::copy(s, s + v.cols, dst.data() + static_cast<size_t>(i) * v.cols);
    }
  };
  gather(vo.logits, out.semantic_logits);
  gather(vo.offsets, out.offsets);
  gather(vo.features, out.features);
  return out;
}

std::vector<float> Model::score_clusters(const PointOutputs& po,
                                         const std::vector<Eigen::Vector3f>& xyz,
                                         const std::vector<std::vector<uint32_t>>& clusters) const {
  Impl& im = *impl_;
  const int m = im.net.m;
  if (po.n != static_cast<int>(xyz.size()) || po.features.size() != size_t(po.n) * m)
    fail("score_clusters: outputs for %d points (%zu features, m = %d) but %zu points given", po.n,
         po.features.size(), m, xyz.size());
  if (clusters.empty()) return {};
  std::lock_guard<std::mutex> lock(im.mu);
  // Only the score workspace: the backbone's may already have been released.
  Workspace& ws = im.score_ws;
  ws.arena.reset();
  // Same centring as forward (float32 xyz_middle), so the cluster geometry matches the reference.
  double mean[3] = {0, 0, 0};
  for (const auto& p : xyz)
    for (int a = 0; a < 3; ++a) mean[a] += p[a];
  for (double& v : mean) v /= static_cast<double>(xyz.size());
  constexpr int kGrid = 14;       // score_fullscale
  constexpr float kScale = 50.f;  // score_scale
  size_t total = 0;
  for (const auto& c : clusters) total += c.size();
  ws.point_coords.resize(total * 4);
  Matrix pf = make_matrix(ws.arena, static_cast<int>(total), m);
  size_t row = 0;
  for (size_t ci = 0; ci < clusters.size(); ++ci) {
    const auto& idx = clusters[ci];
    if (idx.empty()) fail("score_clusters: cluster %zu is empty", ci);
    float cm[3] = {0, 0, 0}, lo[3] = {INFINITY, INFINITY, INFINITY},
          hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    auto middle = [&](uint32_t p, int a) {
      return static_cast<float>(double(xyz[p][a]) - mean[a]);
    };
    for (uint32_t p : idx) {
      if (p >= xyz.size())
        fail("score_clusters: cluster %zu has point %u of %zu", ci, p, xyz.size());
      for (int a = 0; a < 3; ++a) cm[a] += middle(p, a);
    }
    for (float& v : cm) v /= static_cast<float>(idx.size());
    for (uint32_t p : idx)
      for (int a = 0; a < 3; ++a) {
        const float y = middle(p, a) - cm[a];
        lo[a] = std::min(lo[a], y);
        hi[a] = std::max(hi[a], y);
      }
    float ext = 0;
    for (int a = 0; a < 3; ++a) ext = std::max(ext, (hi[a] - lo[a]) / kGrid);
    const float s = std::min(1.f / ext - 0.01f, kScale);
    for (uint32_t p : idx) {
      int32_t* c = &ws.point_coords[row * 4];
      c[0] = static_cast<int32_t>(ci);
      for (int a = 0; a < 3; ++a) {
        const float g = (middle(p, a) - cm[a]) * s + -(lo[a] * s);
        c[a + 1] = std::clamp(static_cast<int32_t>(g), 0, kGrid - 1);
      }
      std::copy(po.features.begin() + static_cast<long>(p) * m,
                po.features.begin() + static_cast<long>(p + 1) * m, pf.row(static_cast<int>(row)));
      ++row;
    }
  }
  if (ws.levels.empty()) ws.levels.resize(1);
  voxelise(ws.point_coords.data(), static_cast<int>(total), {kGrid, kGrid, kGrid},
           static_cast<int>(clusters.size()), ws.levels[0], ws.point_site, ws.sort_scratch);
  Matrix vf = make_matrix(ws.arena, ws.levels[0].n, m);
  site_means(pf, ws.point_site, vf);
  return run_score(im.net, ws, vf, static_cast<int>(clusters.size()), im.pool);
}

}  // namespace hida::nn
