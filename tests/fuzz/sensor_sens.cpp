// libFuzzer: the ScanNet .sens reader, depth decompression and colour decoding.
#include <cstdint>

#include "fuzz_input.hpp"
#include "hida/core/error.hpp"
#include "sensor/sens.hpp"
#include "fuzz_source.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  read_first_frames(fuzz_input_file(data, size, ".sens"), 8);
  return 0;
}
