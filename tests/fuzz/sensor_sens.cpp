// libFuzzer: the ScanNet .sens reader, depth decompression and colour decoding.
#include <cstdint>

#include "fuzz_input.hpp"
#include "hida/core/error.hpp"
#include "sensor/sens.hpp"
#include "sensor/sources.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    auto src = hida::sensor::open_source(fuzz_input_file(data, size, ".sens"));
    hida::DepthFrame f;
    std::vector<hida::ImuSample> imu;
    for (int i = 0; i < 8 && src->read(f, imu, std::chrono::milliseconds(0)) ==
                                 hida::sensor::ReadStatus::frame;
         ++i) {}
  } catch (const hida::Error&) {}
  return 0;
}
