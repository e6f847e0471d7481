// One instruction set's GEMM micro-kernel. Included by kernels.cpp once per ISA with these
// macros defined: KNS (namespace), KTARGET (function attribute), KW (floats per vector), vec,
// mask_t, full_mask(), tail_mask(n), vzero(), vload(p), vloadm(p, m), vstore(p, v),
// vstorem(p, v, m), vbcast(x), vfma(a, b, c) = a * b + c, vadd(a, b), KMAXNB, KROWS(nb).
// Only intrinsics inside: nothing here may be an out-of-line function that other translation
// units could link to with the wrong instruction set.

namespace KNS {

// rows-by-(NB vectors) register tile: acc[p][j] accumulates row p, columns [j*KW, (j+1)*KW).
template <int P, int NB>
KTARGET __attribute__((flatten)) static void tile(const float* const* in, float* const* out,
                                                   const float* w, int cin, int ldw,
                                                   mask_t last, bool accumulate) {
  vec acc[P][NB];
#pragma GCC unroll 16
  for (int p = 0; p < P; ++p)
#pragma GCC unroll 8
    for (int j = 0; j < NB; ++j) acc[p][j] = vzero();
  for (int ci = 0; ci < cin; ++ci) {
    const float* wr = w + static_cast<size_t>(ci) * ldw;
    vec wv[NB];
#pragma GCC unroll 8
    for (int j = 0; j < NB - 1; ++j) wv[j] = vload(wr + j * KW);
    wv[NB - 1] = vloadm(wr + (NB - 1) * KW, last);
#pragma GCC unroll 16
    for (int p = 0; p < P; ++p) {
      const vec b = vbcast(in[p][ci]);
#pragma GCC unroll 8
      for (int j = 0; j < NB; ++j) acc[p][j] = vfma(b, wv[j], acc[p][j]);
    }
  }
#pragma GCC unroll 16
  for (int p = 0; p < P; ++p) {
    float* o = out[p];
#pragma GCC unroll 8
    for (int j = 0; j < NB - 1; ++j)
      vstore(o + j * KW, accumulate ? vadd(vload(o + j * KW), acc[p][j]) : acc[p][j]);
    float* t = o + (NB - 1) * KW;
    vstorem(t, accumulate ? vadd(vloadm(t, last), acc[p][NB - 1]) : acc[p][NB - 1], last);
  }
}

// All rows through tiles of KROWS(NB) rows; the last partial group is padded with a zero
// input row and a scratch output row so every tile is full.
template <int NB>
KTARGET static void column_block(const float* const* in, float* const* out, int rows,
                                 const float* w, int cin, int ldw, mask_t last, int col,
                                 bool accumulate, const float* zero, float* scratch) {
  constexpr int P = KROWS(NB);
  const float* pin[P];
  float* pout[P];
  for (int r0 = 0; r0 < rows; r0 += P) {
    const int n = rows - r0 < P ? rows - r0 : P;
    for (int p = 0; p < P; ++p) {
      pin[p] = p < n ? in[r0 + p] : zero;
      pout[p] = (p < n ? out[r0 + p] : scratch) + col;
    }
    tile<P, NB>(pin, pout, w + col, cin, ldw, last, accumulate);
  }
}

KTARGET static void gemm_rows(const float* const* in, float* const* out, int rows,
                              const float* w, int cin, int cout, bool accumulate,
                              const float* zero) {
  alignas(64) float scratch[kMaxChannels];
  for (int col = 0; col < cout; col += KMAXNB * KW) {
    const int left = cout - col;
    const int nb = left >= KMAXNB * KW ? KMAXNB : (left + KW - 1) / KW;
    const mask_t last = (col + nb * KW <= cout) ? full_mask() : tail_mask(left - (nb - 1) * KW);
    switch (nb) {
      case 1: column_block<1>(in, out, rows, w, cin, cout, last, col, accumulate, zero, scratch); break;
      case 2: column_block<2>(in, out, rows, w, cin, cout, last, col, accumulate, zero, scratch); break;
      case 3: column_block<3>(in, out, rows, w, cin, cout, last, col, accumulate, zero, scratch); break;
      default: column_block<KMAXNB>(in, out, rows, w, cin, cout, last, col, accumulate, zero, scratch); break;
    }
  }
}

}  // namespace KNS
