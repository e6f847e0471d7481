// Small text helpers shared by the wording sources.
#pragma once

#include <cctype>
#include <string>
#include <string_view>

#include "hida/core/error.hpp"

namespace hida::wording {

inline std::string capitalised(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
  return s;
}

// What a benchmark class is called aloud: its name, but "furniture" for otherfurniture.
inline std::string spoken_class(std::string_view benchmark_name) {
  return benchmark_name == "otherfurniture" ? "furniture" : std::string(benchmark_name);
}

// "2.3", "2" (a whole number loses its ".0").
inline std::string tenths(double v) {
  std::string n = strprintf("%.1f", v);
  if (n.ends_with(".0")) n.resize(n.size() - 2);
  return n;
}

}  // namespace hida::wording
