#include "nn/engine.hpp"

#include <algorithm>
#include <utility>
#include <exception>

#include "hida/core/error.hpp"
#include "nn/kernels.hpp"

namespace hida::nn {

// ---- thread pool ----------------------------------------------------------------------------

ThreadPool::ThreadPool(int threads) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this, i] { work(i); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::drain(int worker) {
  for (int t; (t = next_.fetch_add(1, std::memory_order_relaxed)) < tasks_;) {
    try {
      (*job_)(t, worker);
    } catch (...) {
      std::lock_guard<std::mutex> lk(mu_);
      if (!error_) error_ = std::current_exception();
    }
  }
}

void ThreadPool::work(int worker) {
  uint64_t seen = 0;
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    wake_.wait(lk, [&] { return stop_ || generation_ != seen; });
    if (stop_) return;
    seen = generation_;
    lk.unlock();
    drain(worker);
    lk.lock();
    if (--busy_ == 0) done_.notify_one();
  }
}

void ThreadPool::run(int tasks, const std::function<void(int, int)>& fn) {
  if (tasks <= 0) return;
  if (workers_.empty() || tasks == 1) {
    for (int t = 0; t < tasks; ++t) fn(t, 0);
    return;
  }
  std::unique_lock<std::mutex> lk(mu_);
  job_ = &fn;
  tasks_ = tasks;
  next_.store(0, std::memory_order_relaxed);
  busy_ = static_cast<int>(workers_.size());
  error_ = nullptr;
  ++generation_;
  lk.unlock();
  wake_.notify_all();
  drain(0);
  lk.lock();
  done_.wait(lk, [&] { return busy_ == 0; });
  job_ = nullptr;
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

// ---- arena ----------------------------------------------------------------------------------

float* Arena::alloc(size_t floats) {
  floats = (floats + 15) & ~size_t{15};
  for (Block& b : blocks_) {
    if (used_ < b.begin) used_ = b.begin;
    if (used_ + floats <= b.begin + b.floats) {
      float* p = b.base + (used_ - b.begin);
      used_ += floats;
      high_water_ = std::max(high_water_, used_);
      return p;
    }
  }
  // Grow by a quarter of what is held, not by doubling the last block: a pass slightly bigger
  // than the last would otherwise add a block as big as everything held (seen in the daemon's
  // soak, scripts/soak.sh).
  Block nb;
  nb.floats = std::max({floats, size_t{1} << 20, capacity_floats() / 4});
  nb.begin = blocks_.empty() ? 0 : std::max(used_, blocks_.back().begin + blocks_.back().floats);
  nb.data.reset(new float[nb.floats + 16]);
  nb.base =
      reinterpret_cast<float*>((reinterpret_cast<uintptr_t>(nb.data.get()) + 63) & ~uintptr_t{63});
  used_ = nb.begin + floats;
  high_water_ = std::max(high_water_, used_);
  blocks_.push_back(std::move(nb));
  return blocks_.back().base;
}

void Arena::release(size_t mark) { used_ = std::min(used_, mark); }

void Arena::reset() {
  used_ = 0;
  if (blocks_.size() <= 1) return;
  blocks_.clear();
  // One block for the whole pass, with a quarter headroom so that the next, slightly bigger
  // scan needs no second block. Pages a pass never reaches are never touched, so the headroom
  // costs address space, not memory.
  float* p = alloc(high_water_ + high_water_ / 4);
  (void)p;
  used_ = 0;
}

size_t Arena::capacity_floats() const {
  size_t n = 0;
  for (const Block& b : blocks_) n += b.floats;
  return n;
}

Matrix make_matrix(Arena& arena, int rows, int cols) {
  const int ld = (cols + 15) & ~15;  // 64-byte rows
  return {arena.alloc(static_cast<size_t>(std::max(rows, 1)) * ld), rows, cols, ld};
}

// ---- levels ---------------------------------------------------------------------------------

uint64_t pack_key(int b, int x, int y, int z, const std::array<int, 3>& s) {
  return ((static_cast<uint64_t>(b) * (s[0] + 2) + (x + 1)) * (s[1] + 2) + (y + 1)) *
             static_cast<uint64_t>(s[2] + 2) +
         (z + 1);
}

// At least 4 chunks per thread for balance; 128..1024 rows keeps a chunk's outputs in L2 and
// the per-(chunk, K) pair lists long enough to fill the micro-kernel's row tiles.
int chunk_rows(int n, int threads) { return std::clamp(n / std::max(1, threads * 4), 128, 1024); }

size_t Rulebook::pairs() const {
  size_t total = centre >= 0 ? static_cast<size_t>(n_out) : 0;
  for (size_t i = 0; i < static_cast<size_t>(n_chunks) * kvol; ++i) total += src[i].size();
  return total;
}

namespace {

constexpr int kRowBits = 24;  // site rows and point indices < 16.7 M

void check_key_space(const std::array<int, 3>& s, int batch) {
  const double keys = double(batch) * (s[0] + 2) * (s[1] + 2) * (s[2] + 2);
  if (keys >= double(uint64_t{1} << (64 - kRowBits)))
    fail("sparse grid %d x %d x %d (batch %d) is too large to index", s[0], s[1], s[2], batch);
}

void reset_rulebook(Rulebook& rb, int kvol, int centre, int n_out, int threads) {
  rb.kvol = kvol;
  rb.centre = centre;
  rb.n_out = n_out;
  rb.chunk = chunk_rows(n_out, threads);
  rb.n_chunks = (n_out + rb.chunk - 1) / rb.chunk;
  const size_t lists = static_cast<size_t>(rb.n_chunks) * kvol;
  if (rb.src.size() < lists) {
    rb.src.resize(lists);
    rb.dst.resize(lists);
  }
  for (size_t i = 0; i < lists; ++i) {
    rb.src[i].clear();
    rb.dst[i].clear();
  }
}

}  // namespace

void voxelise(const int32_t* pc, int n_points, const std::array<int, 3>& shape, int batch,
              Level& level, std::vector<int32_t>& point_site, std::vector<uint64_t>& scratch) {
  if (n_points >= (1 << kRowBits)) fail("%d points exceed the engine's limit", n_points);
  check_key_space(shape, batch);
  scratch.resize(n_points);
  for (int i = 0; i < n_points; ++i) {
    const int32_t* c = pc + 4 * static_cast<size_t>(i);
    for (int a = 0; a < 3; ++a)
      if (c[a + 1] < 0 || c[a + 1] >= shape[a])
        fail("point %d: voxel coordinate %d outside the grid [0, %d)", i, c[a + 1], shape[a]);
    if (c[0] < 0 || c[0] >= batch) fail("point %d: batch index %d outside [0, %d)", i, c[0], batch);
    scratch[i] = (pack_key(c[0], c[1], c[2], c[3], shape) << kRowBits) | uint64_t(i);
  }
  std::sort(scratch.begin(), scratch.end());
  level.shape = shape;
  level.batch = batch;
  level.keys.clear();
  level.coords.clear();
  point_site.resize(n_points);
  for (int j = 0; j < n_points; ++j) {
    const uint64_t key = scratch[j] >> kRowBits;
    const int i = static_cast<int>(scratch[j] & ((uint64_t{1} << kRowBits) - 1));
    if (level.keys.empty() || level.keys.back() != key) {
      level.keys.push_back(key);
      level.coords.insert(level.coords.end(), pc + 4 * static_cast<size_t>(i),
                          pc + 4 * static_cast<size_t>(i) + 4);
    }
    point_site[i] = static_cast<int32_t>(level.keys.size() - 1);
  }
  level.n = static_cast<int>(level.keys.size());
}

void site_means(const Matrix& pf, const std::vector<int32_t>& point_site, const Matrix& out) {
  std::vector<int> count(out.rows, 0);
  for (int r = 0; r < out.rows; ++r) std::fill(out.row(r), out.row(r) + out.cols, 0.f);
  for (int i = 0; i < pf.rows; ++i) {
    float* o = out.row(point_site[i]);
    const float* f = pf.row(i);
    for (int c = 0; c < out.cols; ++c) o[c] += f[c];
    ++count[point_site[i]];
  }
  for (int r = 0; r < out.rows; ++r) {
    float* o = out.row(r);
    for (int c = 0; c < out.cols; ++c) o[c] /= static_cast<float>(count[r]);
  }
}

void build_subm_rulebook(Level& level, ThreadPool& pool) {
  Rulebook& rb = level.subm;
  reset_rulebook(rb, 27, 13, level.n, pool.size());
  const auto& s = level.shape;
  const uint64_t* keys = level.keys.data();
  const int n = level.n;
  pool.run(rb.n_chunks, [&](int c, int) {
    const int r0 = c * rb.chunk, r1 = std::min(n, r0 + rb.chunk);
    // One merge walk per (dx, dy) column finds the three dz neighbours: keys are sorted with
    // z fastest, so key + delta - 1, key + delta, key + delta + 1 are adjacent if present.
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) {
        const int64_t delta = (int64_t(dx) * (s[1] + 2) + dy) * (s[2] + 2);
        const int kbase = 9 * (dx + 1) + 3 * (dy + 1);
        const uint64_t first = keys[r0] + delta - 1;
        int j = static_cast<int>(std::lower_bound(keys, keys + n, first) - keys);
        for (int r = r0; r < r1; ++r) {
          const uint64_t target = keys[r] + delta;
          while (j < n && keys[j] < target - 1) ++j;
          int jj = j;
          for (int dz = -1; dz <= 1; ++dz) {
            const uint64_t t = target + dz;
            while (jj < n && keys[jj] < t) ++jj;
            if (jj < n && keys[jj] == t) {
              const int k = kbase + dz + 1;
              if (k == 13) continue;
              rb.src[c * 27 + k].push_back(jj);
              rb.dst[c * 27 + k].push_back(r);
            }
          }
        }
      }
  });
}

void build_coarse_level(Level& fine, Level& coarse, ThreadPool& pool) {
  coarse.shape = {fine.shape[0] / 2, fine.shape[1] / 2, fine.shape[2] / 2};  // (S-2)/2+1
  coarse.batch = fine.batch;
  check_key_space(coarse.shape, coarse.batch);
  std::vector<uint64_t> sorted;  // (coarse key, fine row)
  sorted.reserve(fine.n);
  fine.parent.assign(fine.n, -1);
  for (int r = 0; r < fine.n; ++r) {
    const int32_t* c = &fine.coords[4 * static_cast<size_t>(r)];
    const int x = c[1] >> 1, y = c[2] >> 1, z = c[3] >> 1;
    if (x >= coarse.shape[0] || y >= coarse.shape[1] || z >= coarse.shape[2]) continue;  // drop
    sorted.push_back((pack_key(c[0], x, y, z, coarse.shape) << kRowBits) | uint64_t(r));
  }
  std::sort(sorted.begin(), sorted.end());
  coarse.keys.clear();
  coarse.coords.clear();
  for (uint64_t e : sorted) {
    const uint64_t key = e >> kRowBits;
    const int r = static_cast<int>(e & ((uint64_t{1} << kRowBits) - 1));
    if (coarse.keys.empty() || coarse.keys.back() != key) {
      const int32_t* c = &fine.coords[4 * static_cast<size_t>(r)];
      coarse.keys.push_back(key);
      coarse.coords.insert(coarse.coords.end(), {c[0], c[1] >> 1, c[2] >> 1, c[3] >> 1});
    }
    fine.parent[r] = static_cast<int32_t>(coarse.keys.size() - 1);
  }
  coarse.n = static_cast<int>(coarse.keys.size());
  auto child = [&](int r) {
    const int32_t* c = &fine.coords[4 * static_cast<size_t>(r)];
    return ((c[1] & 1) << 2) | ((c[2] & 1) << 1) | (c[3] & 1);  // K = 4a + 2b + c
  };
  Rulebook& down = fine.down;
  reset_rulebook(down, 8, -1, coarse.n, pool.size());
  for (uint64_t e : sorted) {  // ascending coarse row
    const int r = static_cast<int>(e & ((uint64_t{1} << kRowBits) - 1));
    const int o = fine.parent[r];
    const size_t list = static_cast<size_t>(o / down.chunk) * 8 + child(r);
    down.src[list].push_back(r);
    down.dst[list].push_back(o);
  }
  Rulebook& up = fine.up;
  reset_rulebook(up, 8, -1, fine.n, pool.size());
  for (int r = 0; r < fine.n; ++r) {  // ascending fine row
    if (fine.parent[r] < 0) continue;
    const size_t list = static_cast<size_t>(r / up.chunk) * 8 + child(r);
    up.src[list].push_back(fine.parent[r]);
    up.dst[list].push_back(r);
  }
}

// ---- ops ------------------------------------------------------------------------------------

namespace {

struct RowPointers {
  std::vector<const float*> in;
  std::vector<float*> out;
  void fit(size_t n) {
    if (in.size() < n) {
      in.resize(n);
      out.resize(n);
    }
  }
};

RowPointers& row_pointers() {
  thread_local RowPointers p;
  return p;
}

void dense_rows(const Matrix& in, int r0, int r1, const float* w, int cout, const Matrix& out,
                bool accumulate) {
  RowPointers& p = row_pointers();
  p.fit(r1 - r0);
  for (int r = r0; r < r1; ++r) {
    p.in[r - r0] = in.row(r);
    p.out[r - r0] = out.row(r);
  }
  gemm_rows(p.in.data(), p.out.data(), r1 - r0, w, in.cols, cout, accumulate);
}

template <typename F>
void parallel_rows(int rows, ThreadPool& pool, F&& f) {
  const int chunk = std::max(256, rows / (pool.size() * 4) + 1);
  const int tasks = (rows + chunk - 1) / chunk;
  pool.run(tasks, [&](int t, int) { f(t * chunk, std::min(rows, (t + 1) * chunk)); });
}

}  // namespace

void conv(const Rulebook& rb, const Matrix& in, const ConvWeights& w, const Matrix& out,
          const Epilogue& ep, ThreadPool& pool) {
  if (in.cols != w.cin || out.cols != w.cout || rb.kvol != w.kvol || out.rows != rb.n_out ||
      (ep.post.channels && ep.post.channels != w.cout))
    fail("conv: shapes disagree (in %d x %d, weights %d x %d x %d, out %d x %d, rulebook %d)",
         in.rows, in.cols, w.kvol, w.cin, w.cout, out.rows, out.cols, rb.n_out);
  pool.run(rb.n_chunks, [&](int c, int) {
    const int r0 = c * rb.chunk, r1 = std::min(rb.n_out, r0 + rb.chunk);
    // Start each output row from the residual (or zero): a chunk writes only its own rows and
    // reads the residual only there, so the residual may be `out` itself.
    const Matrix* res = ep.residual;
    if (res && res->data != out.data) {
      for (int r = r0; r < r1; ++r) std::copy(res->row(r), res->row(r) + out.cols, out.row(r));
    } else if (!res && rb.centre < 0) {
      for (int r = r0; r < r1; ++r) std::fill(out.row(r), out.row(r) + out.cols, 0.f);
    }
    if (rb.centre >= 0) dense_rows(in, r0, r1, w.offset(rb.centre), w.cout, out, res != nullptr);
    for (int part = 0; part < 2; ++part)
      if (ep.shortcut_in[part])
        dense_rows(*ep.shortcut_in[part], r0, r1, ep.shortcut_w[part], w.cout, out, true);
    RowPointers& p = row_pointers();
    for (int k = 0; k < rb.kvol; ++k) {
      if (k == rb.centre) continue;
      const auto& src = rb.src[static_cast<size_t>(c) * rb.kvol + k];
      const auto& dst = rb.dst[static_cast<size_t>(c) * rb.kvol + k];
      if (src.empty()) continue;
      p.fit(src.size());
      for (size_t i = 0; i < src.size(); ++i) {
        p.in[i] = in.row(src[i]);
        p.out[i] = out.row(dst[i]);
      }
      gemm_rows(p.in.data(), p.out.data(), static_cast<int>(src.size()), w.offset(k), w.cin, w.cout,
                true);
    }
    const float* bias = w.bias.empty() ? nullptr : w.bias.data();
    const float* scale = ep.post.channels ? ep.post.scale : nullptr;
    const float* shift = ep.post.shift;
    if (!bias && !scale && !ep.relu) return;
    for (int r = r0; r < r1; ++r) {
      float* o = out.row(r);
      for (int j = 0; j < out.cols; ++j) {
        float v = o[j];
        if (bias) v += bias[j];
        if (scale) v = v * scale[j] + shift[j];
        if (ep.relu) v = std::max(v, 0.f);
        o[j] = v;
      }
    }
  });
}

void affine(const Matrix& in, const AffineRef& a, bool relu, const Matrix& out, ThreadPool& pool) {
  if (in.cols != a.channels || out.cols != in.cols || out.rows != in.rows)
    fail("affine: shapes disagree (%d x %d, %d channels, out %d x %d)", in.rows, in.cols,
         a.channels, out.rows, out.cols);
  const float* s = a.scale;
  const float* t = a.shift;
  parallel_rows(in.rows, pool, [&](int r0, int r1) {
    for (int r = r0; r < r1; ++r) {
      const float* x = in.row(r);
      float* y = out.row(r);
      if (relu)
        for (int j = 0; j < in.cols; ++j) y[j] = std::max(x[j] * s[j] + t[j], 0.f);
      else
        for (int j = 0; j < in.cols; ++j) y[j] = x[j] * s[j] + t[j];
    }
  });
}

void linear(const Matrix& in, const float* w, const float* bias, bool relu, const Matrix& out,
            ThreadPool& pool) {
  if (out.rows != in.rows) fail("linear: %d input rows but %d output rows", in.rows, out.rows);
  parallel_rows(in.rows, pool, [&](int r0, int r1) {
    dense_rows(in, r0, r1, w, out.cols, out, false);
    if (!bias && !relu) return;
    for (int r = r0; r < r1; ++r) {
      float* o = out.row(r);
      for (int j = 0; j < out.cols; ++j) {
        float v = bias ? o[j] + bias[j] : o[j];
        o[j] = relu ? std::max(v, 0.f) : v;
      }
    }
  });
}

}  // namespace hida::nn
