// Each engine op against PyTorch's dense conv3d / conv_transpose3d (fixtures/ops.safetensors),
// on every instruction set this CPU has; the micro-kernel's ISAs against each other; rulebooks
// against brute force.
#include <random>

#include "fixture.hpp"
#include "hida/core/error.hpp"
#include "nn/engine.hpp"
#include "nn/kernels.hpp"

namespace hida::nn {
namespace {

using test::fixture;
using test::relative_error;
using test::tensor;

std::vector<Isa> isas() {
  std::vector<Isa> v = {Isa::scalar};
  if (best_isa() >= Isa::avx2) v.push_back(Isa::avx2);
  if (best_isa() >= Isa::avx512) v.push_back(Isa::avx512);
  return v;
}

struct IsaGuard {
  Isa saved = active_isa();
  ~IsaGuard() { set_isa(saved); }
};

struct Sites {
  Level level;
  std::vector<int32_t> row_of;  // fixture row -> level row
};

Sites make_sites(const std::vector<float>& coords, std::array<int, 3> shape, int batch,
                 ThreadPool& pool) {
  Sites s;
  std::vector<int32_t> c(coords.begin(), coords.end());
  std::vector<uint64_t> scratch;
  voxelise(c.data(), static_cast<int>(c.size() / 4), shape, batch, s.level, s.row_of, scratch);
  build_subm_rulebook(s.level, pool);
  return s;
}

Matrix load_rows(Arena& arena, const std::vector<float>& values, int cols,
                 const std::vector<int32_t>& row_of) {
  Matrix m = make_matrix(arena, static_cast<int>(values.size() / cols), cols);
  for (size_t i = 0; i < row_of.size(); ++i)
    std::copy(values.begin() + i * cols, values.begin() + (i + 1) * cols, m.row(row_of[i]));
  return m;
}

std::vector<float> fixture_order(const Matrix& m, const std::vector<int32_t>& row_of) {
  std::vector<float> out;
  for (int32_t r : row_of) out.insert(out.end(), m.row(r), m.row(r) + m.cols);
  return out;
}

ConvWeights weights(const SafeTensors& st, const std::string& name) {
  const auto& shape = st.info(name).shape;
  ConvWeights w;
  w.kvol = static_cast<int>(shape[0] * shape[1] * shape[2]);
  w.cin = static_cast<int>(shape[3]);
  w.cout = static_cast<int>(shape[4]);
  w.w = tensor(st, name);
  return w;
}

const std::array<int, 3> kShape = {13, 10, 9};  // make_fixtures.py: odd x -> boundary drop

TEST(NnOps, SubmanifoldAndOneByOneMatchDenseConv3d) {
  const SafeTensors st = SafeTensors::read(fixture("ops.safetensors"));
  ThreadPool pool(2);
  IsaGuard guard;
  for (Isa isa : isas()) {
    set_isa(isa);
    for (const std::string c : {"a", "b", "c"}) {
      SCOPED_TRACE(std::string(isa_name(isa)) + " case " + c);
      Sites s = make_sites(tensor(st, c + ".coords"), kShape, 2, pool);
      Arena arena;
      const ConvWeights w3 = weights(st, c + ".subm_w");
      const Matrix in = load_rows(arena, tensor(st, c + ".features"), w3.cin, s.row_of);
      Matrix out = make_matrix(arena, s.level.n, w3.cout);
      conv(s.level.subm, in, w3, out, {}, pool);
      EXPECT_LT(relative_error(fixture_order(out, s.row_of), tensor(st, c + ".subm_out")), 1e-5);
      const ConvWeights w1 = weights(st, c + ".one_w");
      linear(in, w1.w.data(), nullptr, false, out, pool);
      EXPECT_LT(relative_error(fixture_order(out, s.row_of), tensor(st, c + ".one_out")), 1e-5);
    }
  }
}

TEST(NnOps, StridedAndInverseMatchDenseConvWithBoundaryDrop) {
  const SafeTensors st = SafeTensors::read(fixture("ops.safetensors"));
  ThreadPool pool(2);
  IsaGuard guard;
  for (Isa isa : isas()) {
    set_isa(isa);
    SCOPED_TRACE(isa_name(isa));
    Sites s = make_sites(tensor(st, "a.coords"), kShape, 2, pool);
    Level coarse;
    build_coarse_level(s.level, coarse, pool);
    EXPECT_EQ(coarse.shape, (std::array<int, 3>{6, 5, 4}));
    // fixture coarse rows -> engine coarse rows, by key
    const auto cc = tensor(st, "a.coarse_coords");
    ASSERT_EQ(static_cast<int>(cc.size() / 4), coarse.n);
    std::vector<int32_t> coarse_row;
    for (size_t i = 0; i < cc.size(); i += 4) {
      const uint64_t key =
          pack_key(int(cc[i]), int(cc[i + 1]), int(cc[i + 2]), int(cc[i + 3]), coarse.shape);
      auto it = std::lower_bound(coarse.keys.begin(), coarse.keys.end(), key);
      ASSERT_TRUE(it != coarse.keys.end() && *it == key);
      coarse_row.push_back(static_cast<int32_t>(it - coarse.keys.begin()));
    }
    int dropped = 0;
    for (int32_t p : s.level.parent) dropped += p < 0;
    EXPECT_GT(dropped, 0) << "the fixture grid is odd in x: the last plane has no parent";
    Arena arena;
    const ConvWeights wd = weights(st, "a.down_w");
    const Matrix in = load_rows(arena, tensor(st, "a.features"), wd.cin, s.row_of);
    Matrix out = make_matrix(arena, coarse.n, wd.cout);
    conv(s.level.down, in, wd, out, {}, pool);
    EXPECT_LT(relative_error(fixture_order(out, coarse_row), tensor(st, "a.down_out")), 1e-5);
    const ConvWeights wu = weights(st, "a.up_w");
    const Matrix cin = load_rows(arena, tensor(st, "a.coarse_features"), wu.cin, coarse_row);
    Matrix fine = make_matrix(arena, s.level.n, wu.cout);
    conv(s.level.up, cin, wu, fine, {}, pool);
    EXPECT_LT(relative_error(fixture_order(fine, s.row_of), tensor(st, "a.up_out")), 1e-5);
  }
}

TEST(NnOps, MicroKernelsAgreeAcrossIsasForManyShapes) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1, 1);
  IsaGuard guard;
  for (int cin : {1, 3, 6, 16, 35, 80, 160})
    for (int cout : {1, 3, 8, 16, 20, 33, 48, 64, 80, 96, 160}) {
      const int rows = 29;
      std::vector<float> in(rows * cin), w(cin * cout), init(rows * cout);
      for (float& v : in) v = u(rng);
      for (float& v : w) v = u(rng);
      for (float& v : init) v = u(rng);
      std::vector<std::vector<float>> results;
      for (Isa isa : isas()) {
        set_isa(isa);
        std::vector<float> out = init;
        std::vector<const float*> pin;
        std::vector<float*> pout;
        for (int r = 0; r < rows; ++r) {  // scattered rows: reversed order
          pin.push_back(&in[r * cin]);
          pout.push_back(&out[(rows - 1 - r) * cout]);
        }
        gemm_rows(pin.data(), pout.data(), rows, w.data(), cin, cout, true);
        results.push_back(out);
      }
      for (size_t i = 1; i < results.size(); ++i)
        ASSERT_LT(relative_error(results[i], results[0]), 1e-5) << cin << " -> " << cout;
    }
}

TEST(NnOps, SubmRulebookEqualsBruteForceNeighbours) {
  const SafeTensors st = SafeTensors::read(fixture("ops.safetensors"));
  ThreadPool pool(2);
  Sites s = make_sites(tensor(st, "a.coords"), kShape, 2, pool);
  const Level& lv = s.level;
  size_t expected = 0;
  for (int o = 0; o < lv.n; ++o)
    for (int p = 0; p < lv.n; ++p) {
      const int32_t* a = &lv.coords[4 * o];
      const int32_t* b = &lv.coords[4 * p];
      if (a[0] == b[0] && std::abs(a[1] - b[1]) <= 1 && std::abs(a[2] - b[2]) <= 1 &&
          std::abs(a[3] - b[3]) <= 1)
        ++expected;
    }
  EXPECT_EQ(lv.subm.pairs(), expected);
  for (int c = 0; c < lv.subm.n_chunks; ++c)
    for (int k = 0; k < 27; ++k) {
      const auto& src = lv.subm.src[c * 27 + k];
      const auto& dst = lv.subm.dst[c * 27 + k];
      for (size_t i = 0; i < src.size(); ++i) {
        const int d[3] = {k / 9 - 1, k / 3 % 3 - 1, k % 3 - 1};
        for (int a = 0; a < 3; ++a)
          ASSERT_EQ(lv.coords[4 * src[i] + 1 + a], lv.coords[4 * dst[i] + 1 + a] + d[a]);
        if (i) { ASSERT_LT(dst[i - 1], dst[i]); }
        ASSERT_EQ(dst[i] / lv.subm.chunk, c);
      }
    }
}

TEST(NnOps, ArenaReusesOneBlockAfterWarmUp) {
  Arena arena;
  for (int pass = 0; pass < 3; ++pass) {
    arena.reset();
    float* a = arena.alloc(1 << 21);
    const size_t mark = arena.mark();
    float* b = arena.alloc(1 << 22);
    arena.release(mark);
    float* c = arena.alloc(10);
    EXPECT_EQ(reinterpret_cast<uintptr_t>(a) % 64, 0u);
    EXPECT_EQ(b, c) << "released space is reused";
    EXPECT_NE(a, b);
  }
  EXPECT_GE(arena.high_water_bytes(), ((size_t{1} << 21) + (size_t{1} << 22)) * sizeof(float));
}

// A pass that outgrows the arena must not double what it holds: the daemon's perception job
// would otherwise peak at several times the activations it needs.
TEST(NnOps, ArenaGrowthStaysCloseToWhatThePassUses) {
  Arena arena;
  auto pass = [&](int megafloats) {
    arena.reset();
    for (int i = 0; i < megafloats; ++i) arena.alloc(size_t{1} << 20);
    EXPECT_LE(arena.capacity_bytes(), arena.high_water_bytes() * 4 / 3 + (size_t{4} << 20))
        << megafloats << " M floats";
  };
  pass(40);
  const size_t warm = (arena.reset(), arena.capacity_bytes());
  EXPECT_LE(warm, arena.high_water_bytes() * 5 / 4 + 64);
  pass(44);  // a scan 10 % bigger than any before fits the headroom: nothing new is allocated
  EXPECT_EQ(arena.capacity_bytes(), warm);
  pass(80);  // twice as big: grows, but by what is needed
}

TEST(NnOps, ThreadPoolRunsEveryTaskOnceAndPropagatesErrors) {
  ThreadPool pool(3);
  for (int round = 0; round < 50; ++round) {
    std::vector<std::atomic<int>> hits(97);
    pool.run(97, [&](int t, int w) {
      ASSERT_LT(w, pool.size());
      hits[t].fetch_add(1);
    });
    for (auto& h : hits) ASSERT_EQ(h.load(), 1);
  }
  auto failing = [](int t, int) {
    if (t == 7) hida::fail("task %d", t);
  };
  EXPECT_THROW(pool.run(10, failing), hida::Error);
}

}  // namespace
}  // namespace hida::nn
