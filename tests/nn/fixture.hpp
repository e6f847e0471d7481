// Helpers for the nn tests: fixtures (tests/nn/fixtures/*.safetensors) and comparisons.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "nn/safetensors.hpp"

namespace hida::nn::test {

inline std::string fixture(const std::string& name) {
  return std::string(HIDA_SOURCE_DIR) + "/tests/nn/fixtures/" + name;
}

inline std::vector<float> tensor(const SafeTensors& st, const std::string& name) {
  return st.f32(name, st.info(name).shape);
}

// Max |a - b| relative to max |b| (the output's scale), the exactness measure of issue 5.
inline double relative_error(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  double err = 0, scale = 1e-12;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    err = std::max(err, std::abs(double(a[i]) - double(b[i])));
    scale = std::max(scale, std::abs(double(b[i])));
  }
  return err / scale;
}

}  // namespace hida::nn::test
