// The fuzzers of recording readers all end the same way: open the input as a source and read its
// first frames, which must give frames or a hida::Error, never a crash.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "hida/core/error.hpp"
#include "sensor/sources.hpp"

inline void read_first_frames(const std::string& path, int most) {
  try {
    auto src = hida::sensor::open_source(path);
    hida::DepthFrame f;
    std::vector<hida::ImuSample> imu;
    for (int i = 0; i < most && src->read(f, imu, std::chrono::milliseconds(0)) ==
                                    hida::sensor::ReadStatus::frame;
         ++i) {}
  } catch (const hida::Error&) {}
}
