// NumPy .npy files (format versions 1-3, little-endian, C order): the shared data's layout.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hida::perception {

struct NpyArray {
  char kind = 0;      // 'f' float, 'i' signed, 'u' unsigned, 'b' bool
  int item_size = 0;  // bytes
  std::vector<size_t> shape;
  std::vector<uint8_t> bytes;  // raw little-endian data, product(shape) * item_size
  size_t count() const;
  double get(size_t i) const;  // element i as double, whatever its dtype
};

// Parses .npy bytes; `origin` names the file in errors. Throws hida::Error naming the offset of
// a truncated or malformed header, a big-endian or Fortran-order array, or an unknown dtype.
NpyArray parse_npy(const uint8_t* data, size_t size, const std::string& origin);
NpyArray read_npy(const std::string& path);
// A 1-d integer array (labels) as int32; values outside int32 are an error.
std::vector<int32_t> read_npy_labels(const std::string& path);

}  // namespace hida::perception
