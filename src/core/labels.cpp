#include "hida/core/labels.hpp"

#include <cctype>
#include <string>

namespace hida {

int class_from_nyu40(int32_t nyu40_id) {
  for (int c = 0; c < kNumClasses; ++c)
    if (kClasses[c].nyu40_id == nyu40_id) return c;
  return -1;
}

std::optional<int> class_from_name(std::string_view name) {
  std::string key;
  for (char ch : name) key += ch == '_' ? ' ' : char(std::tolower(static_cast<unsigned char>(ch)));
  for (int c = 0; c < kNumClasses; ++c)
    if (kClasses[c].name == key) return c;
  if (key == "other furniture") return class_from_name("otherfurniture");
  return std::nullopt;
}

}  // namespace hida
