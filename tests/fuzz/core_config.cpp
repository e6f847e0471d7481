#include <string>

#include "hida/config/config.hpp"
#include "hida/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    hida::parse_config(std::string(reinterpret_cast<const char*>(data), size), "fuzz");
  } catch (const hida::Error&) {}
  return 0;
}
