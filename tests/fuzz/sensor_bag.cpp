// libFuzzer: the ROS bag container reader and the RealSense message decoding on top of it.
#include <cstdint>
#include <exception>

#include "fuzz_input.hpp"
#include "hida/core/error.hpp"
#include "sensor/rosbag.hpp"
#include "fuzz_source.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    hida::sensor::BagReader bag({data, size}, "fuzz.bag");
    for (const auto& m : bag.messages()) bag.read(m);
  } catch (const hida::Error&) {}
  read_first_frames(fuzz_input_file(data, size, ".bag"), 8);
  return 0;
}
