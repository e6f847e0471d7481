// Room's queries and its surface samples: what the renderer and perception's tests see of a room.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "hida/core/error.hpp"
#include "sim/designs.hpp"
#include "sim/geometry.hpp"

namespace hida::sim {

// ---- Room ----------------------------------------------------------------------------------

bool Room::contains_xy(const Eigen::Vector2d& p) const {
  bool inside = false;  // even-odd rule
  for (size_t i = 0, j = footprint.size() - 1; i < footprint.size(); j = i++) {
    const Eigen::Vector2d &a = footprint[i], &b = footprint[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

const RoomObject* Room::object(int instance_id) const {
  auto it = std::lower_bound(objects.begin(), objects.end(), instance_id,
                             [](const RoomObject& o, int id) { return o.instance_id < id; });
  return it != objects.end() && it->instance_id == instance_id ? &*it : nullptr;
}

Eigen::AlignedBox3d Room::bounds() const {
  Eigen::AlignedBox3d b;
  for (const Primitive& p : primitives) {
    const Eigen::AlignedBox3f pb = primitive_bounds(p);
    b.extend(pb.min().cast<double>());
    b.extend(pb.max().cast<double>());
  }
  return b;
}

namespace {

// Distance from p to the footprint polygon's outline when p lies outside it, else 0.
double distance_outside(const Room& room, const Eigen::Vector2d& p) {
  if (room.contains_xy(p)) return 0;
  double best = 1e9;
  const auto& fp = room.footprint;
  for (size_t i = 0; i < fp.size(); ++i) {
    const Eigen::Vector2d a = fp[i], b = fp[(i + 1) % fp.size()];
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    best = std::min(best, (a + t * (b - a) - p).norm());
  }
  return best;
}

}  // namespace

// About one sample per spacing^2 of each triangle's area (the fractions carried from triangle to
// triangle), at points of the R2 low-discrepancy sequence folded into the triangle: even
// coverage without a random stream, so the same mesh always gives the same samples.
template <class Emit>
void sample_mesh(const Primitive& p, const Eigen::Matrix3d& R, double spacing, Emit&& emit) {
  const TriangleMesh& m = *p.mesh;
  const double per_area = 1.0 / (spacing * spacing);
  double carry = 0.5;
  uint64_t k = 0;
  for (const auto& tri : m.triangles) {
    Eigen::Vector3d v[3];
    for (int i = 0; i < 3; ++i)
      v[i] = p.center + R * m.vertices[tri[size_t(i)]].cast<double>().cwiseProduct(p.half_extents);
    const Eigen::Vector3d cross = (v[1] - v[0]).cross(v[2] - v[0]);
    const double area = cross.norm() / 2;
    if (!(area > 0)) continue;
    carry += area * per_area;
    const Eigen::Vector3d n = cross.normalized();
    for (; carry >= 1; carry -= 1, ++k) {
      double a = std::fmod(0.5 + 0.7548776662466927 * double(k), 1.0),
             b = std::fmod(0.5 + 0.5698402909980532 * double(k), 1.0);
      if (a + b > 1) a = 1 - a, b = 1 - b;
      const Eigen::Vector3d x = v[0] + a * (v[1] - v[0]) + b * (v[2] - v[0]);
      // Meshes are two-sided: the sample takes the side facing away from its part's centre.
      emit(p, x, n.dot(x - p.center) >= 0 ? n : Eigen::Vector3d(-n));
    }
  }
}

PointCloud Room::surface_samples(double spacing) const {
  if (!(spacing > 0)) fail("surface_samples: spacing must be positive, got %g", spacing);
  const Bvh bvh(primitives);
  PointCloud out;
  auto emit = [&](const Primitive& p, const Eigen::Vector3d& x, const Eigen::Vector3d& n) {
    const Eigen::Vector3d probe = x + n * 0.002;  // just in front of the face
    if (probe.z() <= 0 && p.nyu40_id != kNyuFloor) return;
    if (probe.z() < 0 || probe.z() > ceiling_height) return;
    if (distance_outside(*this, probe.head<2>()) > kWallThickness / 2) return;
    if (bvh.contains(probe.cast<float>(), 0.0f)) return;
    out.xyz.push_back(x.cast<float>());
    out.normals.push_back(n.cast<float>());
    out.rgb.push_back(p.albedo);
    out.semantic.push_back(p.nyu40_id);
    out.instance.push_back(p.instance_id);
  };
  for (const Primitive& p : primitives) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(p.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d& h = p.half_extents;
    if (p.shape == Primitive::Shape::mesh) {
      if (p.mesh) sample_mesh(p, R, spacing, emit);
    } else if (p.shape == Primitive::Shape::box) {
      for (int axis = 0; axis < 3; ++axis)
        for (int sign : {-1, 1}) {
          const int u = (axis + 1) % 3, v = (axis + 2) % 3;
          const int nu = std::max(1, int(std::ceil(2 * h[u] / spacing))),
                    nv = std::max(1, int(std::ceil(2 * h[v] / spacing)));
          Eigen::Vector3d ln = Eigen::Vector3d::Zero();
          ln[axis] = sign;
          const Eigen::Vector3d n = R * ln;
          for (int i = 0; i < nu; ++i)
            for (int j = 0; j < nv; ++j) {
              Eigen::Vector3d l;
              l[axis] = sign * h[axis];
              l[u] = -h[u] + 2 * h[u] * (i + 0.5) / nu;
              l[v] = -h[v] + 2 * h[v] * (j + 0.5) / nv;
              emit(p, p.center + R * l, n);
            }
        }
    } else {
      const double r = h.x();
      const int na = std::max(6, int(std::ceil(2 * std::numbers::pi * r / spacing))),
                nz = std::max(1, int(std::ceil(2 * h.z() / spacing)));
      for (int i = 0; i < na; ++i) {
        const double a = 2 * std::numbers::pi * (i + 0.5) / na;
        const Eigen::Vector3d n(std::cos(a), std::sin(a), 0);
        for (int j = 0; j < nz; ++j)
          emit(
              p,
              p.center + Eigen::Vector3d(r * n.x(), r * n.y(), -h.z() + 2 * h.z() * (j + 0.5) / nz),
              n);
      }
      const int nc = std::max(1, int(std::ceil(2 * r / spacing)));
      for (int sign : {-1, 1})
        for (int i = 0; i < nc; ++i)
          for (int j = 0; j < nc; ++j) {
            const double x = -r + 2 * r * (i + 0.5) / nc, y = -r + 2 * r * (j + 0.5) / nc;
            if (x * x + y * y > r * r) continue;
            emit(p, p.center + Eigen::Vector3d(x, y, sign * h.z()), Eigen::Vector3d(0, 0, sign));
          }
    }
  }
  return out;
}

}  // namespace hida::sim
