#include "fuzz_input.hpp"
#include "hida/core/error.hpp"
#include "hida/core/point_cloud.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const hida::PointCloud c = hida::read_ply(fuzz_input_file(data, size, ".ply"));
    c.validate();
  } catch (const hida::Error&) {}
  return 0;
}
