// Small text helpers shared by the wording sources.
#pragma once

#include <cctype>
#include <string>

#include "hida/core/error.hpp"

namespace hida::wording {

inline std::string capitalised(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
  return s;
}

// "2.3", "2" (a whole number loses its ".0").
inline std::string tenths(double v) {
  std::string n = strprintf("%.1f", v);
  if (n.ends_with(".0")) n.resize(n.size() - 2);
  return n;
}

}  // namespace hida::wording
