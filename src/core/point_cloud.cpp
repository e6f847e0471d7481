#include "hida/core/point_cloud.hpp"

#include "hida/core/error.hpp"

namespace hida {

void PointCloud::validate() const {
  const size_t n = xyz.size();
  auto check = [n](size_t m, const char* what) {
    if (m != 0 && m != n) fail("point cloud: %s has %zu entries for %zu points", what, m, n);
  };
  check(rgb.size(), "rgb");
  check(intensity.size(), "intensity");
  check(normals.size(), "normals");
  check(semantic.size(), "semantic");
  check(instance.size(), "instance");
}

void PointCloud::push_back_from(const PointCloud& o, size_t i) {
  xyz.push_back(o.xyz[i]);
  if (!o.rgb.empty()) rgb.push_back(o.rgb[i]);
  if (!o.intensity.empty()) intensity.push_back(o.intensity[i]);
  if (!o.normals.empty()) normals.push_back(o.normals[i]);
  if (!o.semantic.empty()) semantic.push_back(o.semantic[i]);
  if (!o.instance.empty()) instance.push_back(o.instance[i]);
}

void PointCloud::reserve(size_t n) {
  xyz.reserve(n);
  rgb.reserve(n);
  intensity.reserve(n);
  normals.reserve(n);
  semantic.reserve(n);
  instance.reserve(n);
}

}  // namespace hida
