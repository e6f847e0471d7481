// Point clouds as structure of arrays, and PLY I/O with ScanNet's label conventions.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>
#include <Eigen/Core>

namespace hida {

struct PointCloud {
  std::vector<Eigen::Vector3f> xyz;
  std::vector<std::array<uint8_t, 3>> rgb;  // empty or one per point
  std::vector<float> intensity;             // empty or one per point
  std::vector<Eigen::Vector3f> normals;     // empty or one per point
  std::vector<int32_t> semantic;            // empty or NYU40 id per point (0 = unlabelled)
  std::vector<int32_t> instance;            // empty or instance id per point (0 = none)

  size_t size() const { return xyz.size(); }
  bool empty() const { return xyz.empty(); }
  bool has_rgb() const { return !rgb.empty(); }
  bool has_labels() const { return !semantic.empty() && !instance.empty(); }
  // Throws hida::Error if an optional array is neither empty nor size() long.
  void validate() const;
  // Appends one point of `other` (which must carry the same optional arrays).
  void push_back_from(const PointCloud& other, size_t i);
  void reserve(size_t n);
};

// Reads the vertices of an ASCII or binary little-endian PLY (faces are ignored). Recognised
// vertex properties: x y z, red green blue (or r g b), nx ny nz, intensity, label / semantic /
// semantic_id / nyu40 (-> semantic), instance / instance_id / objectId (-> instance).
// Throws hida::Error naming the file and byte offset of a truncated or malformed file.
PointCloud read_ply(const std::string& path);
// Writes a binary little-endian PLY with every array the cloud carries. Labels are written as
// int properties `semantic` and `instance`. The file appears atomically (temp file + rename).
void write_ply(const std::string& path, const PointCloud& cloud);

}  // namespace hida
