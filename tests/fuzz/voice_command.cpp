// parse_command on arbitrary text (what hidactl forwards): never crashes, and whatever it
// accepts is a well-formed command.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "hida/core/labels.hpp"
#include "hida/voice/voice.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto c =
      hida::voice::parse_command(std::string_view(reinterpret_cast<const char*>(data), size));
  using K = hida::voice::CommandKind;
  if (c.kind == K::find && (c.class_index < 0 || c.class_index >= hida::kNumClasses)) std::abort();
  if (c.kind == K::set_range && !(c.range_m > 0 && c.range_m <= 10)) std::abort();
  return 0;
}
