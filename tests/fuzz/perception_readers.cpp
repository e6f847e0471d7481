// libFuzzer target for perception's own readers: the .npy parser and the .pcd parser (ascii,
// binary, binary_compressed/LZF). The first byte picks the reader; the rest is the file.
#include <cstdint>
#include <string>

#include "hida/core/error.hpp"
#include "perception/npy.hpp"
#include "perception/pcd.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  try {
    if (data[0] & 1) {
      const hida::PointCloud c = hida::perception::parse_pcd(data + 1, size - 1, "fuzz.pcd");
      c.validate();
    } else {
      const hida::perception::NpyArray a =
          hida::perception::parse_npy(data + 1, size - 1, "fuzz.npy");
      double sum = 0;
      for (size_t i = 0; i < a.count(); ++i) sum += a.get(i);
      (void)sum;
    }
  } catch (const hida::Error&) {}
  return 0;
}
