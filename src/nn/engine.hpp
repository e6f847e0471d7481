// The sparse-conv engine's machinery: a thread pool, a float arena, sparse voxel levels with
// their rulebooks, and the ops (conv through rulebooks, affine+ReLU, voxelise/devoxelise).
//
// Layout decisions (why):
// * Sites of a level are stored sorted by their packed linear key (b, x, y, z; z fastest).
//   Neighbour search is then a merge walk over sorted keys (sequential memory, no hash probes),
//   and rows that are neighbours in space are close in memory, which is what the conv's
//   gathers want. Row order is internal: outputs are per point.
// * A rulebook lists, per chunk of output rows and per kernel offset K, the (input row, output
//   row) pairs, output rows ascending. Chunks are the unit of parallel work: a chunk's outputs
//   are written by one thread only, so no atomics and no per-K barriers. The subm centre
//   offset (K = 13) is not stored: it is a plain GEMM over the chunk's rows.
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace hida::nn {

// ---- thread pool ----------------------------------------------------------------------------

// Fixed workers; run(n, fn) calls fn(task, worker) for task in [0, n) on all workers plus the
// caller and returns when all are done. Tasks are claimed from an atomic counter.
class ThreadPool {
 public:
  explicit ThreadPool(int threads);  // total threads including the caller; 0 = hardware
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  int size() const { return static_cast<int>(workers_.size()) + 1; }
  void run(int tasks, const std::function<void(int task, int worker)>& fn);

 private:
  void work(int worker);
  void drain(int worker);
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable wake_, done_;
  const std::function<void(int, int)>* job_ = nullptr;
  int tasks_ = 0;
  uint64_t generation_ = 0;
  int busy_ = 0;
  std::atomic<int> next_{0};
  bool stop_ = false;
  std::exception_ptr error_;
};

// ---- arena ----------------------------------------------------------------------------------

// Bump allocator for one forward pass. mark()/release() free temporaries in stack order.
// When a pass needs more than the current block, extra blocks are taken; the next reset()
// replaces them by one block of the high-water size (plus headroom), so after warm-up nothing
// is allocated.
class Arena {
 public:
  float* alloc(size_t floats);  // 64-byte aligned
  size_t mark() const { return used_; }
  void release(size_t mark);
  void reset();
  size_t high_water_bytes() const { return high_water_ * sizeof(float); }
  size_t capacity_bytes() const { return capacity_floats() * sizeof(float); }

 private:
  struct Block {
    std::unique_ptr<float[]> data;
    float* base = nullptr;
    size_t floats = 0, begin = 0;
  };
  size_t capacity_floats() const;
  std::vector<Block> blocks_;
  size_t used_ = 0, high_water_ = 0;
};

// ---- sparse levels and rulebooks ------------------------------------------------------------

struct Matrix {  // a row-major view with row stride ld (floats)
  float* data = nullptr;
  int rows = 0, cols = 0, ld = 0;
  float* row(int r) const { return data + static_cast<size_t>(r) * ld; }
  Matrix cols_range(int c0, int c1) const { return {data + c0, rows, c1 - c0, ld}; }
};
Matrix make_matrix(Arena&, int rows, int cols);

struct Rulebook {
  int kvol = 0;     // 27 subm, 8 strided / inverse
  int centre = -1;  // subm: K of the (o, o) pairs, handled as a dense GEMM
  int n_out = 0, chunk = 0, n_chunks = 0;
  // [chunk * kvol + K]; entries past n_chunks * kvol are spare capacity from earlier passes
  std::vector<std::vector<int32_t>> src, dst;
  size_t pairs() const;  // including the implicit centre pairs
};

struct Level {
  int n = 0;
  std::array<int, 3> shape{};  // spatial shape S per axis
  int batch = 1;
  std::vector<int32_t> coords;  // n x 4 (b, x, y, z), rows sorted by key
  std::vector<uint64_t> keys;   // packed linear key per row (strictly ascending)
  Rulebook subm;                // 3x3x3 submanifold
  Rulebook down, up;            // strided conv to the next level, and its inverse
  std::vector<int32_t> parent;  // per row: row in the next level, -1 if dropped
};

uint64_t pack_key(int b, int x, int y, int z, const std::array<int, 3>& shape);
int chunk_rows(int n, int threads);

// Points (n x 4 int coords b, x, y, z inside `shape`) to the sites of `level`, sorted by key;
// point_site[i] = row of point i's site. Returns nothing allocated after warm-up when the
// vectors passed in keep their capacity.
void voxelise(const int32_t* point_coords, int n_points, const std::array<int, 3>& shape, int batch,
              Level& level, std::vector<int32_t>& point_site, std::vector<uint64_t>& scratch);
// Mean of each site's point features (rows in point order within a site, as PointGroup).
void site_means(const Matrix& point_features, const std::vector<int32_t>& point_site,
                const Matrix& out);
// The 3x3x3 submanifold rulebook of a level whose keys are set.
void build_subm_rulebook(Level& level, ThreadPool& pool);
// Next level from `fine` (floor(p/2), boundary drop); fills fine.parent/down/up and coarse's
// coords/keys/shape (coarse.subm is built separately).
void build_coarse_level(Level& fine, Level& coarse, ThreadPool& pool);

// ---- ops ------------------------------------------------------------------------------------

struct ConvWeights {
  int kvol = 0, cin = 0, cout = 0;
  std::vector<float> w;     // [kvol][cin][cout]
  std::vector<float> bias;  // empty or [cout] (a folded BatchNorm's shift)
  const float* offset(int k) const { return w.data() + static_cast<size_t>(k) * cin * cout; }
};

struct AffineRef {  // y = x * scale + shift per channel
  const float* scale = nullptr;
  const float* shift = nullptr;
  int channels = 0;
};

struct Affine {  // an inference BatchNorm, folded
  std::vector<float> scale, shift;
  int channels() const { return static_cast<int>(scale.size()); }
  AffineRef ref(int c0 = 0, int c1 = -1) const {
    if (c1 < 0) c1 = channels();
    return {scale.data() + c0, shift.data() + c0, c1 - c0};
  }
};

// What a conv adds to its sum before writing: a residual (an identity shortcut, or a 1x1 conv
// over up to two column blocks of other inputs) and the bias, then post affine and ReLU. This
// lets a residual block's second conv also produce the sum and a following BN-ReLU.
struct Epilogue {
  // The sum starts from it, row by row, so it may be `out` itself: a block updated in place.
  const Matrix* residual = nullptr;
  const Matrix* shortcut_in[2] = {nullptr, nullptr};
  const float* shortcut_w[2] = {nullptr, nullptr};  // [cin_part][cout]
  AffineRef post;                                   // channels 0: none
  bool relu = false;
};

// out = sum over K of rulebook pairs in[src] * W[K] (+ centre GEMM), then the epilogue.
void conv(const Rulebook& rb, const Matrix& in, const ConvWeights& w, const Matrix& out,
          const Epilogue& ep, ThreadPool& pool);
// out = relu(in * scale + shift) (relu optional); shapes must agree.
void affine(const Matrix& in, const AffineRef& a, bool relu, const Matrix& out, ThreadPool& pool);
// out = in * W (+ bias, relu): dense per-row linear map, W [cin][cout].
void linear(const Matrix& in, const float* w, const float* bias, bool relu, const Matrix& out,
            ThreadPool& pool);

}  // namespace hida::nn
