// libFuzzer: the ROS bag container reader and the RealSense message decoding on top of it.
#include <cstdint>
#include <exception>

#include "fuzz_input.hpp"
#include "hida/core/error.hpp"
#include "sensor/rosbag.hpp"
#include "sensor/sources.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    hida::sensor::BagReader bag({data, size}, "fuzz.bag");
    for (const auto& m : bag.messages()) bag.read(m);
  } catch (const hida::Error&) {}
  try {
    auto src = hida::sensor::open_source(fuzz_input_file(data, size, ".bag"));
    hida::DepthFrame f;
    std::vector<hida::ImuSample> imu;
    for (int i = 0; i < 8 && src->read(f, imu, std::chrono::milliseconds(0)) ==
                                 hida::sensor::ReadStatus::frame;
         ++i) {}
  } catch (const hida::Error&) {}
  return 0;
}
