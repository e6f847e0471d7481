// The readers of Sweet Home 3D's catalogues: OBJ, MTL and Java properties, and the
// normalisation of what they read into mesh parts.
#include <string_view>

#include "hida/core/error.hpp"
#include "sim/furniture.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const hida::sim::ObjModel obj = hida::sim::parse_obj(text);
    hida::sim::mesh_parts(obj, {}, {1, 0, 0, 0, 1, 0, 0, 0, 1});
  } catch (const hida::Error&) {}
  try {
    hida::sim::parse_mtl(text);
  } catch (const hida::Error&) {}
  hida::sim::parse_properties(text);
  return 0;
}
