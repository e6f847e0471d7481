// Values read from a byte buffer at any alignment, in host (little-endian) order: what the binary
// file readers (PLY, PCD, .npy) decode with.
#pragma once

#include <cstring>

namespace hida {

template <class T>
T load_unaligned(const void* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

}  // namespace hida
