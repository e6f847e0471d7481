// Compute kernels of the sparse-conv engine, one implementation per instruction set, picked at
// run time (the build never assumes more than x86-64 baseline).
#pragma once

#include <cstddef>

namespace hida::nn {

enum class Isa { scalar, avx2, avx512 };

const char* isa_name(Isa);
Isa best_isa();     // what this CPU supports
Isa active_isa();   // what the kernels use now (best_isa() unless overridden)
void set_isa(Isa);  // for tests and the benchmark; throws hida::Error if unsupported

// The one GEMM micro-kernel everything runs on (sparse convs, centre offsets, 1x1 convs,
// linear heads): for p < rows,
//   out_rows[p][0:cout]  = (accumulate ? out_rows[p] : 0) + in_rows[p][0:cin] * W
// with W row-major [cin][cout]. Row pointers make gathers and scatters free: a sparse conv
// passes its rulebook's input and output rows. No two out_rows may alias.
// Rows are processed in register tiles of several rows x up to 64 (AVX-512) output channels,
// W streamed from L1; any cin and cout (a masked tail vector handles cout % width).
void gemm_rows(const float* const* in_rows, float* const* out_rows, int rows, const float* w,
               int cin, int cout, bool accumulate);

// Largest channel count the kernels accept (sizes their stack scratch rows).
constexpr int kMaxChannels = 1024;

}  // namespace hida::nn
