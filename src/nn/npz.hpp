// NumPy .npy / .npz I/O for the engine's outputs (and the ScanNet vertex arrays): an .npz is a
// zip archive (store method, no compression) of .npy files, which numpy.load reads directly.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hida::nn {

struct NpyArray {
  std::string name;  // member name without ".npy"
  std::vector<int64_t> shape;
  std::vector<float> data;  // float32, C order
};

// Bytes of a version 1.0 .npy file holding a little-endian float32 array.
std::vector<uint8_t> npy_bytes(const NpyArray& a);
// Writes an .npz atomically; throws hida::Error on I/O failure.
void write_npz(const std::string& path, const std::vector<NpyArray>& arrays);
// Reads a C-order little-endian float32 (<f4) or float64 (<f8, converted) .npy file.
NpyArray read_npy(const std::string& path);

}  // namespace hida::nn
