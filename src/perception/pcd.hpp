// PCL's .pcd point-cloud files (v0.7, as PCL writes them): DATA ascii, binary and
// binary_compressed (LZF). Fields kept: x y z, rgb / rgba, normal_x normal_y normal_z,
// intensity, label (-> semantic). Organised clouds keep their NaN points (the caller drops them).
#pragma once

#include <cstdint>
#include <string>

#include "hida/core/point_cloud.hpp"

namespace hida::perception {

// Throws hida::Error naming `origin` and the byte offset of a truncated or malformed file.
// Never allocates more than a small multiple of `size`.
PointCloud parse_pcd(const uint8_t* data, size_t size, const std::string& origin);

}  // namespace hida::perception
