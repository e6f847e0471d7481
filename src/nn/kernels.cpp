// Run-time dispatch between the scalar, AVX2+FMA and AVX-512 GEMM micro-kernels. The vector
// versions are the same template (kernels_tile.inc) instantiated under a function-level target
// attribute, so this file builds for baseline x86-64 and uses what the CPU has.
#include "nn/kernels.hpp"

#include <atomic>
#include <immintrin.h>

#include "hida/core/error.hpp"

namespace hida::nn {
namespace {

alignas(64) const float kZeroRow[kMaxChannels] = {};

// ---- AVX-512F: 16 floats per vector, 32 registers ------------------------------------------
#define KNS avx512
#define KTARGET __attribute__((target("avx512f,fma")))
#define KW 16
#define KMAXNB 4
#define KROWS(nb) ((nb) == 1 ? 12 : (nb) == 2 ? 12 : (nb) == 3 ? 8 : 6)
using vec = __m512;
using mask_t = __mmask16;
#define full_mask() static_cast<__mmask16>(0xFFFF)
#define tail_mask(n) static_cast<__mmask16>((1u << (n)) - 1u)
#define vzero() _mm512_setzero_ps()
#define vload(p) _mm512_loadu_ps(p)
#define vloadm(p, m) _mm512_maskz_loadu_ps((m), (p))
#define vstore(p, v) _mm512_storeu_ps((p), (v))
#define vstorem(p, v, m) _mm512_mask_storeu_ps((p), (m), (v))
#define vbcast(x) _mm512_set1_ps(x)
#define vfma(a, b, c) _mm512_fmadd_ps((a), (b), (c))
#define vadd(a, b) _mm512_add_ps((a), (b))
#include "nn/kernels_tile.inc"
#undef KNS
#undef KTARGET
#undef KW
#undef KMAXNB
#undef KROWS
#undef full_mask
#undef tail_mask
#undef vzero
#undef vload
#undef vloadm
#undef vstore
#undef vstorem
#undef vbcast
#undef vfma
#undef vadd

// ---- AVX2 + FMA: 8 floats per vector, 16 registers ------------------------------------------
namespace avx2_detail {
// maskload/maskstore take a per-lane sign mask; lanes [0, n) on.
__attribute__((target("avx2"))) inline __m256i lanes(int n) {
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
}
}  // namespace avx2_detail
#define KNS avx2
#define KTARGET __attribute__((target("avx2,fma")))
#define KW 8
#define KMAXNB 2
#define KROWS(nb) ((nb) == 1 ? 8 : (nb) == 2 ? 4 : 2)
using vec2 = __m256;
#define vec vec2
#define mask_t __m256i
#define full_mask() _mm256_set1_epi32(-1)
#define tail_mask(n) avx2_detail::lanes(n)
#define vzero() _mm256_setzero_ps()
#define vload(p) _mm256_loadu_ps(p)
#define vloadm(p, m) _mm256_maskload_ps((p), (m))
#define vstore(p, v) _mm256_storeu_ps((p), (v))
#define vstorem(p, v, m) _mm256_maskstore_ps((p), (m), (v))
#define vbcast(x) _mm256_set1_ps(x)
#define vfma(a, b, c) _mm256_fmadd_ps((a), (b), (c))
#define vadd(a, b) _mm256_add_ps((a), (b))
#include "nn/kernels_tile.inc"

// ---- scalar: the portable fallback and a third opinion in tests -----------------------------
void gemm_rows_scalar(const float* const* in, float* const* out, int rows, const float* w, int cin,
                      int cout, bool accumulate) {
  float acc[kMaxChannels];
  for (int p = 0; p < rows; ++p) {
    for (int c = 0; c < cout; ++c) acc[c] = 0.f;
    for (int ci = 0; ci < cin; ++ci) {
      const float a = in[p][ci];
      const float* wr = w + static_cast<size_t>(ci) * cout;
      for (int c = 0; c < cout; ++c) acc[c] += a * wr[c];
    }
    for (int c = 0; c < cout; ++c) out[p][c] = accumulate ? out[p][c] + acc[c] : acc[c];
  }
}

Isa detect() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) return Isa::avx512;
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return Isa::avx2;
  return Isa::scalar;
}

std::atomic<Isa> g_isa{detect()};

}  // namespace

const char* isa_name(Isa isa) {
  switch (isa) {
    case Isa::avx512: return "avx512";
    case Isa::avx2: return "avx2";
    default: return "scalar";
  }
}

Isa best_isa() {
  static const Isa best = detect();
  return best;
}

Isa active_isa() { return g_isa.load(std::memory_order_relaxed); }

void set_isa(Isa isa) {
  if (static_cast<int>(isa) > static_cast<int>(best_isa()))
    fail("this CPU does not support %s (best: %s)", isa_name(isa), isa_name(best_isa()));
  g_isa.store(isa, std::memory_order_relaxed);
}

void gemm_rows(const float* const* in_rows, float* const* out_rows, int rows, const float* w,
               int cin, int cout, bool accumulate) {
  if (rows <= 0) return;
  if (cin > kMaxChannels || cout > kMaxChannels)
    fail("gemm_rows: %d -> %d channels exceeds the engine's limit of %d", cin, cout, kMaxChannels);
  switch (active_isa()) {
    case Isa::avx512:
      avx512::gemm_rows(in_rows, out_rows, rows, w, cin, cout, accumulate, kZeroRow);
      break;
    case Isa::avx2:
      avx2::gemm_rows(in_rows, out_rows, rows, w, cin, cout, accumulate, kZeroRow);
      break;
    default: gemm_rows_scalar(in_rows, out_rows, rows, w, cin, cout, accumulate); break;
  }
}

}  // namespace hida::nn
