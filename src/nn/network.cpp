#include "nn/network.hpp"

#include <chrono>
#include <cmath>
#include <ctime>

#include <nlohmann/json.hpp>

#include "hida/core/error.hpp"
#include "nn/kernels.hpp"

namespace hida::nn {
namespace {

using Shape = std::vector<int64_t>;

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double cpu_now() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

int meta_int(const SafeTensors& st, const std::string& key, int lo, int hi) {
  const std::string& v = st.meta(key);
  char* end = nullptr;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end || x < lo || x > hi)
    fail("%s: metadata '%s' = '%s', expected an integer in [%d, %d]", st.label().c_str(),
         key.c_str(), v.c_str(), lo, hi);
  return static_cast<int>(x);
}

float meta_float(const SafeTensors& st, const std::string& key, float fallback) {
  auto it = st.metadata().find(key);
  if (it == st.metadata().end()) return fallback;
  char* end = nullptr;
  const float x = std::strtof(it->second.c_str(), &end);
  if (it->second.empty() || *end || !std::isfinite(x) || x <= 0)
    fail("%s: metadata '%s' = '%s' is not a positive number", st.label().c_str(), key.c_str(),
         it->second.c_str());
  return x;
}

// A JSON list of one score per class ("[0.6, 0.55, ...]"), or empty when the key is absent.
// Scores above 1 are allowed: such a class is never reached (models/calibrate.py).
std::vector<float> meta_class_scores(const SafeTensors& st, const std::string& key, int classes) {
  auto it = st.metadata().find(key);
  if (it == st.metadata().end()) return {};
  const char* f = st.label().c_str();
  nlohmann::json j = nlohmann::json::parse(it->second, nullptr, false);
  if (!j.is_array() || static_cast<int>(j.size()) != classes)
    fail("%s: metadata '%s' is not a JSON list of %d numbers (one per class)", f, key.c_str(),
         classes);
  std::vector<float> out;
  for (const auto& v : j) {
    const double x = v.is_number() ? v.get<double>() : -1;
    if (!(x >= 0 && x <= 2))
      fail("%s: metadata '%s' holds '%s', expected scores in [0, 2]", f, key.c_str(),
           v.dump().c_str());
    out.push_back(static_cast<float>(x));
  }
  return out;
}

class Loader {
 public:
  Loader(const SafeTensors& st, float eps) : st_(st), eps_(eps) {}

  Affine bn(const std::string& p, int c) const {
    const auto w = st_.f32(p + ".weight", {c}), b = st_.f32(p + ".bias", {c});
    const auto mean = st_.f32(p + ".running_mean", {c}), var = st_.f32(p + ".running_var", {c});
    if (st_.has(p + ".num_batches_tracked")) (void)st_.info(p + ".num_batches_tracked");
    Affine a;
    a.scale.resize(c);
    a.shift.resize(c);
    for (int i = 0; i < c; ++i) {
      if (var[i] < 0)
        fail("%s: '%s.running_var'[%d] is negative", st_.label().c_str(), p.c_str(), i);
      const double s = double(w[i]) / std::sqrt(double(var[i]) + eps_);
      a.scale[i] = static_cast<float>(s);
      a.shift[i] = static_cast<float>(double(b[i]) - double(mean[i]) * s);
    }
    return a;
  }

  ConvWeights conv(const std::string& name, int k, int cin, int cout) const {
    ConvWeights w;
    w.kvol = k * k * k;
    w.cin = cin;
    w.cout = cout;
    w.w = st_.f32(name, {k, k, k, cin, cout});
    return w;
  }

  // Linear [out][in] + bias, returned transposed to [in][out] for gemm_rows.
  void linear(const std::string& p, int in, int out, std::vector<float>& w,
              std::vector<float>& b) const {
    const auto src = st_.f32(p + ".weight", {out, in});
    b = st_.f32(p + ".bias", {out});
    w.assign(static_cast<size_t>(in) * out, 0.f);
    for (int o = 0; o < out; ++o)
      for (int i = 0; i < in; ++i)
        w[static_cast<size_t>(i) * out + o] = src[static_cast<size_t>(o) * in + i];
  }

  ResBlock block(const std::string& p, int cin, int cout) const {
    ResBlock r;
    r.cin = cin;
    r.cout = cout;
    r.bn1 = bn(p + ".conv_branch.0", cin);
    r.conv1 = conv(p + ".conv_branch.2.weight", 3, cin, cout);
    // BN2 directly follows conv1 (ReLU only after it): fold it into conv1's columns.
    const Affine bn2 = bn(p + ".conv_branch.3", cout);
    for (size_t i = 0; i < r.conv1.w.size(); ++i) r.conv1.w[i] *= bn2.scale[i % cout];
    r.conv1.bias = bn2.shift;
    r.conv2 = conv(p + ".conv_branch.5.weight", 3, cout, cout);
    if (cin != cout) r.shortcut = st_.f32(p + ".i_branch.0.weight", {1, 1, 1, cin, cout});
    return r;
  }

  std::vector<ResBlock> blocks(const std::string& p, const std::vector<int>& cins, int c) const {
    std::vector<ResBlock> out;
    for (size_t i = 0; i < cins.size(); ++i)
      out.push_back(block(p + ".block" + std::to_string(i), cins[i], c));
    return out;
  }

  // PointGroup's UBlock naming; suffixes: decoder name suffixes ({""} or {"_sem", "_off"}).
  UNet unet(const std::string& prefix, const std::vector<int>& planes, int reps,
            const std::vector<std::string>& suffixes) const {
    UNet u;
    u.decoders = static_cast<int>(suffixes.size());
    std::string p = prefix;
    for (size_t l = 0; l < planes.size(); ++l, p += "u.") {
      UNetLevel lv;
      const int c = planes[l];
      lv.channels = c;
      lv.blocks = blocks(p + "blocks", std::vector<int>(reps, c), c);
      if (l + 1 < planes.size()) {
        lv.down_bn = bn(p + "conv.0", c);
        lv.down = conv(p + "conv.2.weight", 2, c, planes[l + 1]);
        std::vector<int> tail_in;
        for (int i = 0; i < reps; ++i) tail_in.push_back(c * (i == 0 ? 2 : 1));
        for (const auto& s : suffixes) {
          Decoder d;
          d.bn = bn(p + "deconv" + s + ".0", planes[l + 1]);
          d.up = conv(p + "deconv" + s + ".2.weight", 2, planes[l + 1], c);
          d.tail = blocks(p + "blocks_tail" + s, tail_in, c);
          lv.decoders.push_back(std::move(d));
        }
      }
      u.levels.push_back(std::move(lv));
    }
    return u;
  }

 private:
  const SafeTensors& st_;
  double eps_;
};

}  // namespace

std::string Network::display_name() const {
  if (architecture == "ddunet" && levels == 5 && (m == 16 || m == 32))
    return m == 16 ? "ddunet-s" : "ddunet-l";
  std::string name = architecture;
  if (!(architecture == "pointgroup" && levels == 7 && m == 16))
    name += "-m" + std::to_string(m) + "-l" + std::to_string(levels);
  return name;
}

Network Network::load(const SafeTensors& st) {
  Network n;
  const char* f = st.label().c_str();
  n.architecture = st.meta("architecture");
  if (n.architecture != "pointgroup" && n.architecture != "ddunet")
    fail("%s: metadata architecture '%s' is not 'pointgroup' or 'ddunet'", f,
         n.architecture.c_str());
  auto layout = st.metadata().find("weight_layout");
  if (layout != st.metadata().end() && layout->second != "RSCK")
    fail(
        "%s: weight_layout '%s'; the engine reads spconv 1.x RSCK [k,k,k,Cin,Cout] "
        "(models/convert.py writes it)",
        f, layout->second.c_str());
  n.m = meta_int(st, "m", 1, kMaxChannels / 8);
  n.levels = meta_int(st, "levels", 2, 10);
  n.in_channels = meta_int(st, "in_channels", 1, kMaxChannels);
  n.classes = meta_int(st, "classes", 1, kMaxChannels);
  n.block_reps = meta_int(st, "block_reps", 1, 8);
  if (n.m * n.levels > kMaxChannels / 2)
    fail("%s: m = %d with %d levels exceeds the engine's channel limit", f, n.m, n.levels);
  n.bn_eps = meta_float(st, "bn_eps", 1e-4f);
  n.input_scale = meta_float(st, "input_scale", 50.f);
  // Without the key: 1.5 voxels, PointGroup's 0.03 m at its scale 50 (models/convert.py).
  n.cluster_radius = meta_float(st, "cluster_radius", 1.5f / n.input_scale);
  n.certain_thresholds = meta_class_scores(st, "certain_thresholds", n.classes);
  n.maybe_thresholds = meta_class_scores(st, "maybe_thresholds", n.classes);
  auto coords = st.metadata().find("use_coords");
  n.use_coords = coords == st.metadata().end() || coords->second == "1";
  const int expected_in = n.use_coords ? 6 : 3;
  if (n.in_channels != expected_in)
    fail("%s: in_channels %d, but the input path gives %d (rgb%s)", f, n.in_channels, expected_in,
         n.use_coords ? " + xyz" : "");

  const bool dual = n.architecture == "ddunet";
  const std::vector<std::string> suffixes =
      dual ? std::vector<std::string>{"_sem", "_off"} : std::vector<std::string>{""};
  n.semantic_decoder = 0;
  n.offset_decoder = dual ? 1 : 0;
  n.score_decoder = 0;
  if (dual) {
    auto si = st.metadata().find("score_input");
    const std::string s = si == st.metadata().end() ? "semantic" : si->second;
    if (s != "semantic" && s != "offset")
      fail("%s: metadata score_input '%s' is not 'semantic' or 'offset'", f, s.c_str());
    n.score_decoder = s == "offset" ? 1 : 0;
  }

  Loader ld(st, n.bn_eps);
  const int m = n.m;
  n.input_conv = ld.conv("input_conv.0.weight", 3, n.in_channels, m);
  std::vector<int> planes;
  for (int l = 1; l <= n.levels; ++l) planes.push_back(l * m);
  n.unet = ld.unet("unet.", planes, n.block_reps, suffixes);
  for (const auto& s : suffixes) n.output_layers.push_back(ld.bn("output_layer" + s + ".0", m));
  ld.linear("linear", m, n.classes, n.linear_w, n.linear_b);
  ld.linear("offset.0", m, m, n.offset_w, n.offset_b);
  const Affine obn = ld.bn("offset.1", m);  // Linear then BN: fold into the Linear
  for (size_t i = 0; i < n.offset_w.size(); ++i) n.offset_w[i] *= obn.scale[i % m];
  for (int j = 0; j < m; ++j) n.offset_b[j] = n.offset_b[j] * obn.scale[j] + obn.shift[j];
  ld.linear("offset_linear", m, 3, n.offset_linear_w, n.offset_linear_b);
  n.score_unet = ld.unet("score_unet.", {m, 2 * m}, n.block_reps, {""});
  n.score_output = ld.bn("score_outputlayer.0", m);
  ld.linear("score_linear", m, 1, n.score_w, n.score_b);
  st.check_all_used();
  return n;
}

// ---- forward --------------------------------------------------------------------------------

namespace {

class Runner {
 public:
  Runner(Workspace& ws, ThreadPool& pool, int level_offset = 0)
      : ws_(ws), pool_(pool), level_offset_(level_offset) {}

  Matrix alloc(int rows, int cols) { return make_matrix(ws_.arena, rows, cols); }

  void conv(int level, const char* kind, const Rulebook& rb, const Matrix& in, const ConvWeights& w,
            const Matrix& out, const Epilogue& ep) {
    const double t0 = ws_.profile ? now() : 0, c0 = ws_.profile ? cpu_now() : 0;
    nn::conv(rb, in, w, out, ep, pool_);
    if (ws_.profile) {
      const double dt = now() - t0, dc = cpu_now() - c0;
      ws_.profile->convs.push_back({level + 1, kind, w.cin, w.cout, rb.pairs(), dt, dc});
      add_level_time(level, dt, dc);
    }
  }

  void affine(int level, const Matrix& in, const AffineRef& a, const Matrix& out) {
    const double t0 = ws_.profile ? now() : 0, c0 = ws_.profile ? cpu_now() : 0;
    nn::affine(in, a, true, out, pool_);
    if (ws_.profile) add_level_time(level, now() - t0, cpu_now() - c0);
  }

  // A residual block over the column concatenation of `parts` (one part, or [skip, upsampled]).
  void block(int level, const ResBlock& b, const std::vector<const Matrix*>& parts,
             const Matrix& out, const AffineRef& post) {
    const Level& lv = ws_.levels[level];
    const size_t mark = ws_.arena.mark();
    const int n = parts[0]->rows;
    Matrix act = alloc(n, b.cin);
    int c0 = 0;
    for (const Matrix* p : parts) {
      affine(level, *p, b.bn1.ref(c0, c0 + p->cols), act.cols_range(c0, c0 + p->cols));
      c0 += p->cols;
    }
    if (c0 != b.cin) fail("residual block: %d input channels, expected %d", c0, b.cin);
    Matrix h = alloc(n, b.cout);
    Epilogue e1;
    e1.relu = true;
    conv(level, "subm", lv.subm, act, b.conv1, h, e1);
    Epilogue e2;
    if (b.shortcut.empty()) {
      e2.residual = parts[0];
    } else {
      int r0 = 0;
      for (size_t i = 0; i < parts.size(); ++i) {
        e2.shortcut_in[i] = parts[i];
        e2.shortcut_w[i] = b.shortcut.data() + static_cast<size_t>(r0) * b.cout;
        r0 += parts[i]->cols;
      }
    }
    e2.post = post;
    e2.relu = post.channels > 0;
    conv(level, "subm", lv.subm, h, b.conv2, out, e2);
    ws_.arena.release(mark);
  }

  // A chain of blocks, all written into `out` (which may be the single input part itself): the
  // first reads `parts`, the others update `out` in place; the last fuses `post`.
  void blocks(int level, const std::vector<ResBlock>& bs, const std::vector<const Matrix*>& parts,
              const Matrix& out, const AffineRef& post) {
    for (size_t i = 0; i < bs.size(); ++i) {
      if (i > 0 && !bs[i].shortcut.empty())
        fail("residual block %zu of a chain changes its width; only the first may", i);
      const bool last = i + 1 == bs.size();
      block(level, bs[i], i == 0 ? parts : std::vector<const Matrix*>{&out}, out,
            last ? post : AffineRef{});
    }
  }

  // Levels [l, L) of `u` on x (raw level-l features, overwritten: x's rows become the level's
  // skip features, so the input costs no second buffer). outs[d] receives decoder d's output
  // at level l with posts[d] (the consumer's BN-ReLU) applied.
  void unet(const UNet& u, int l, const Matrix& x, const std::vector<AffineRef>& posts,
            const std::vector<Matrix>& outs) {
    const UNetLevel& lv = u.levels[l];
    const int lvl = l + level_offset_;
    const size_t mark = ws_.arena.mark();
    const bool deepest = l + 1 == static_cast<int>(u.levels.size());
    const bool in_place = x.cols == lv.channels && lv.blocks.front().shortcut.empty();
    Matrix skip = deepest && posts.size() == 1 && posts[0].channels == 0 ? outs[0]
                  : in_place                                             ? x
                             : alloc(x.rows, lv.channels);
    blocks(lvl, lv.blocks, {&x}, skip, {});
    if (deepest) {
      for (size_t d = 0; d < outs.size(); ++d)
        if (posts[d].channels) affine(lvl, skip, posts[d], outs[d]);
      ws_.arena.release(mark);
      return;
    }
    const Level& fine = ws_.levels[lvl];
    const Level& coarse = ws_.levels[lvl + 1];
    const int c1 = u.levels[l + 1].channels;
    Matrix c = alloc(coarse.n, c1);
    {
      // BN-ReLU(skip) feeds only the strided conv: free it before descending, so that it
      // does not stay resident through the coarser levels and both decoders.
      const size_t amark = ws_.arena.mark();
      Matrix a = alloc(x.rows, lv.channels);
      affine(lvl, skip, lv.down_bn.ref(), a);
      conv(lvl, "down", fine.down, a, lv.down, c, {});
      ws_.arena.release(amark);
    }
    std::vector<AffineRef> inner_posts;
    std::vector<Matrix> inner;
    for (const Decoder& d : lv.decoders) {
      inner_posts.push_back(d.bn.ref());
      inner.push_back(alloc(coarse.n, c1));
    }
    unet(u, l + 1, c, inner_posts, inner);
    for (size_t d = 0; d < lv.decoders.size(); ++d) {
      const size_t dmark = ws_.arena.mark();
      Matrix up = alloc(x.rows, lv.channels);
      conv(lvl, "up", fine.up, inner[d], lv.decoders[d].up, up, {});
      blocks(lvl, lv.decoders[d].tail, {&skip, &up}, outs[d], posts[d]);
      ws_.arena.release(dmark);
    }
    ws_.arena.release(mark);
  }

  void build_levels(int first, int count) {
    const double t0 = now();
    if (static_cast<int>(ws_.levels.size()) < first + count) ws_.levels.resize(first + count);
    for (int l = first; l < first + count; ++l) {
      if (l > first) build_coarse_level(ws_.levels[l - 1], ws_.levels[l], pool_);
      build_subm_rulebook(ws_.levels[l], pool_);
    }
    if (ws_.profile) ws_.profile->rulebook_s += now() - t0;
  }

 private:
  void add_level_time(int level, double dt, double dc) {
    auto& v = ws_.profile->level_s;
    auto& c = ws_.profile->level_cpu_s;
    if (static_cast<int>(v.size()) <= level) {
      v.resize(level + 1, 0.0);
      c.resize(level + 1, 0.0);
    }
    v[level] += dt;
    c[level] += dc;
  }

  Workspace& ws_;
  ThreadPool& pool_;
  int level_offset_;
};

}  // namespace

VoxelOutputs run_backbone(const Network& net, Workspace& ws, const Matrix& features,
                          ThreadPool& pool) {
  Runner run(ws, pool);
  run.build_levels(0, net.levels);
  const int n = ws.levels[0].n;
  Matrix x = run.alloc(n, net.m);
  run.conv(0, "input", ws.levels[0].subm, features, net.input_conv, x, {});
  std::vector<Matrix> outs;
  std::vector<AffineRef> posts;
  for (int d = 0; d < net.unet.decoders; ++d) {
    outs.push_back(run.alloc(n, net.m));
    posts.push_back(net.output_layers[d].ref());
  }
  run.unet(net.unet, 0, x, posts, outs);
  const double t0 = now();
  VoxelOutputs vo;
  vo.features = outs[net.score_decoder];
  vo.logits = run.alloc(n, net.classes);
  linear(outs[net.semantic_decoder], net.linear_w.data(), net.linear_b.data(), false, vo.logits,
         pool);
  Matrix h = run.alloc(n, net.m);
  linear(outs[net.offset_decoder], net.offset_w.data(), net.offset_b.data(), true, h, pool);
  vo.offsets = run.alloc(n, 3);
  linear(h, net.offset_linear_w.data(), net.offset_linear_b.data(), false, vo.offsets, pool);
  if (ws.profile) ws.profile->heads_s += now() - t0;
  return vo;
}

std::vector<float> run_score(const Network& net, Workspace& ws, const Matrix& features,
                             int clusters, ThreadPool& pool) {
  Runner run(ws, pool);
  run.build_levels(0, 2);
  const int n = ws.levels[0].n;
  Matrix out = run.alloc(n, net.m);
  run.unet(net.score_unet, 0, features, {net.score_output.ref()}, {out});
  std::vector<float> pooled(static_cast<size_t>(clusters) * net.m, -INFINITY);
  for (int r = 0; r < n; ++r) {
    const int c = ws.levels[0].coords[4 * static_cast<size_t>(r)];
    float* p = &pooled[static_cast<size_t>(c) * net.m];
    for (int j = 0; j < net.m; ++j) p[j] = std::max(p[j], out.row(r)[j]);
  }
  std::vector<float> scores(clusters);
  for (int c = 0; c < clusters; ++c) {
    double s = net.score_b[0];
    for (int j = 0; j < net.m; ++j)
      s += double(pooled[static_cast<size_t>(c) * net.m + j]) * net.score_w[j];
    scores[c] = static_cast<float>(1.0 / (1.0 + std::exp(-s)));
  }
  return scores;
}

}  // namespace hida::nn
