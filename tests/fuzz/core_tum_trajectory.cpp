#include "fuzz_input.hpp"
#include "hida/core/error.hpp"
#include "hida/core/pose.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    hida::read_tum_trajectory(fuzz_input_file(data, size, ".txt"));
  } catch (const hida::Error&) {}
  return 0;
}
