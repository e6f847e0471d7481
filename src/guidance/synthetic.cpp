#include "guidance/synthetic.hpp"

#include <algorithm>
#include <cmath>

namespace hida::guidance::synthetic {

namespace {
void push(PointCloud& cloud, const Eigen::Vector3d& p, int32_t nyu40, int instance) {
  cloud.xyz.push_back(p.cast<float>());
  cloud.semantic.push_back(nyu40);
  cloud.instance.push_back(instance);
}
Eigen::Vector2d rotate(const Eigen::Vector2d& v, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}
int steps(double length, double spacing) {
  return std::max(1, static_cast<int>(std::ceil(length / spacing)));
}
}  // namespace

void add_box(PointCloud& cloud, const Box& b, double spacing) {
  const int nx = steps(2 * b.half.x(), spacing), ny = steps(2 * b.half.y(), spacing);
  const int nz = steps(b.z1 - b.z0, spacing);
  auto at = [&](double u, double v, double z) {  // u, v in [-1, 1] over the box's own axes
    const Eigen::Vector2d xy = b.center + rotate({u * b.half.x(), v * b.half.y()}, b.yaw);
    return Eigen::Vector3d(xy.x(), xy.y(), z);
  };
  for (int i = 0; i <= nx; ++i)
    for (int j = 0; j <= ny; ++j)
      push(cloud, at(-1 + 2.0 * i / nx, -1 + 2.0 * j / ny, b.z1), b.nyu40, b.instance_id);
  for (int k = 0; k < nz; ++k) {
    const double z = b.z0 + (b.z1 - b.z0) * k / nz;
    for (int i = 0; i <= nx; ++i) {
      push(cloud, at(-1 + 2.0 * i / nx, -1, z), b.nyu40, b.instance_id);
      push(cloud, at(-1 + 2.0 * i / nx, 1, z), b.nyu40, b.instance_id);
    }
    for (int j = 1; j < ny; ++j) {
      push(cloud, at(-1, -1 + 2.0 * j / ny, z), b.nyu40, b.instance_id);
      push(cloud, at(1, -1 + 2.0 * j / ny, z), b.nyu40, b.instance_id);
    }
  }
}

void add_floor(PointCloud& cloud, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
               double spacing, const std::function<bool(const Eigen::Vector2d&)>& keep) {
  for (double x = lo.x(); x <= hi.x(); x += spacing)
    for (double y = lo.y(); y <= hi.y(); y += spacing)
      if (!keep || keep({x, y})) push(cloud, {x, y, 0.0}, 2, 0);
}

Eigen::Vector2d nearest_on_footprint(const Box& b, const Eigen::Vector2d& p) {
  const Eigen::Vector2d local = rotate(p - b.center, -b.yaw);
  const Eigen::Vector2d clamped = local.cwiseMax(-b.half).cwiseMin(b.half);
  return b.center + rotate(clamped, b.yaw);
}

double distance_to_footprint(const Box& b, const Eigen::Vector2d& p) {
  return (nearest_on_footprint(b, p) - p).norm();
}

}  // namespace hida::guidance::synthetic
