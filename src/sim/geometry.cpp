#include "sim/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hida::sim {

Eigen::AlignedBox3f primitive_bounds(const Primitive& p) {
  Eigen::Vector3f half;
  if (p.shape == Primitive::Shape::cylinder) {
    half = p.half_extents.cast<float>();
  } else {
    const double c = std::abs(std::cos(p.yaw)), s = std::abs(std::sin(p.yaw));
    half = Eigen::Vector3f(float(c * p.half_extents.x() + s * p.half_extents.y()),
                           float(s * p.half_extents.x() + c * p.half_extents.y()),
                           float(p.half_extents.z()));
  }
  const Eigen::Vector3f c = p.center.cast<float>();
  return {c - half, c + half};
}

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// Entry distance of a ray into an axis-aligned box, or +inf if it misses within [t_min, t_max].
inline float slab_entry(const float lo[3], const float hi[3], const float o[3], const float inv[3],
                        float t_min, float t_max) {
  for (int a = 0; a < 3; ++a) {
    float t0 = (lo[a] - o[a]) * inv[a], t1 = (hi[a] - o[a]) * inv[a];
    if (t0 > t1) std::swap(t0, t1);
    t_min = t0 > t_min ? t0 : t_min;
    t_max = t1 < t_max ? t1 : t_max;
  }
  return t_min <= t_max ? t_min : kInf;
}

inline float surface_area(const Eigen::AlignedBox3f& b) {
  if (b.isEmpty()) return 0;
  const Eigen::Vector3f e = b.sizes();
  return 2 * (e.x() * e.y() + e.y() * e.z() + e.z() * e.x());
}

}  // namespace

namespace {

std::vector<Eigen::AlignedBox3f> primitive_boxes(const std::vector<Primitive>& primitives) {
  std::vector<Eigen::AlignedBox3f> boxes;
  boxes.reserve(primitives.size());
  for (const Primitive& p : primitives) boxes.push_back(primitive_bounds(p));
  return boxes;
}

std::vector<Eigen::AlignedBox3f> triangle_boxes(const TriangleMesh& m) {
  std::vector<Eigen::AlignedBox3f> boxes;
  boxes.reserve(m.triangles.size());
  for (const auto& tri : m.triangles) {
    Eigen::AlignedBox3f b(m.vertices[tri[0]]);
    b.extend(m.vertices[tri[1]]);
    b.extend(m.vertices[tri[2]]);
    boxes.push_back(b);
  }
  return boxes;
}

}  // namespace

Bvh::Bvh(const std::vector<Primitive>& primitives) : tree_(primitive_boxes(primitives), 2) {
  shapes_.reserve(primitives.size());
  for (const Primitive& p : primitives) {
    Shape s;
    for (int a = 0; a < 3; ++a)
      s.center[a] = float(p.center[a]), s.half[a] = float(p.half_extents[a]);
    s.cos_yaw = float(std::cos(p.yaw));
    s.sin_yaw = float(std::sin(p.yaw));
    s.kind = p.shape;
    s.mesh = -1;
    if (p.shape == Primitive::Shape::mesh) {
      for (float& h : s.half) h = std::max(h, 1e-4f);  // a flat part still scales invertibly
      if (!p.mesh) s.kind = Primitive::Shape::box;  // a mesh primitive without its mesh: its bounds
      else {
        for (size_t m = 0; m < meshes_.size(); ++m)
          if (meshes_[m].mesh == p.mesh.get()) s.mesh = int32_t(m);
        if (s.mesh < 0) {
          s.mesh = int32_t(meshes_.size());
          meshes_.push_back({p.mesh.get(), BoxTree(triangle_boxes(*p.mesh), 4)});
        }
      }
    }
    shapes_.push_back(s);
  }
}

BoxTree::BoxTree(const std::vector<Eigen::AlignedBox3f>& boxes, uint32_t leaf_size) {
  order.resize(boxes.size());
  for (uint32_t i = 0; i < order.size(); ++i) order[i] = i;
  nodes.reserve(2 * boxes.size() + 1);
  if (!order.empty()) build(0, order.size(), boxes, leaf_size);
}

// Binned surface-area heuristic on centroids; leaves of at most `leaf_size` items.
uint32_t BoxTree::build(size_t begin, size_t end, const std::vector<Eigen::AlignedBox3f>& boxes,
                        uint32_t leaf_size) {
  std::vector<uint32_t>& ids = order;
  const uint32_t index = uint32_t(nodes.size());
  nodes.push_back({});
  Eigen::AlignedBox3f bounds, centroids;
  for (size_t i = begin; i < end; ++i) {
    bounds.extend(boxes[ids[i]]);
    centroids.extend(boxes[ids[i]].center());
  }
  auto make_leaf = [&] {
    Node& n = nodes[index];
    for (int a = 0; a < 3; ++a) n.lo[a] = bounds.min()[a], n.hi[a] = bounds.max()[a];
    n.first = uint32_t(begin);
    n.count = uint32_t(end - begin);
    return index;
  };
  const size_t count = end - begin;
  if (count <= leaf_size) return make_leaf();

  constexpr int kBins = 16;
  float best_cost = kInf;
  int best_axis = -1, best_split = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const float lo = centroids.min()[axis], extent = centroids.max()[axis] - lo;
    if (extent <= 1e-6f) continue;
    Eigen::AlignedBox3f bin_box[kBins];
    int bin_count[kBins] = {};
    for (size_t i = begin; i < end; ++i) {
      const int b = std::min(kBins - 1, int((boxes[ids[i]].center()[axis] - lo) / extent * kBins));
      bin_box[b].extend(boxes[ids[i]]);
      ++bin_count[b];
    }
    float right_area[kBins];
    int right_count[kBins];
    Eigen::AlignedBox3f acc;
    int n = 0;
    for (int b = kBins - 1; b > 0; --b) {
      acc.extend(bin_box[b]);
      n += bin_count[b];
      right_area[b] = surface_area(acc);
      right_count[b] = n;
    }
    acc.setEmpty();
    n = 0;
    for (int b = 0; b < kBins - 1; ++b) {
      acc.extend(bin_box[b]);
      n += bin_count[b];
      if (n == 0 || right_count[b + 1] == 0) continue;
      const float cost = surface_area(acc) * n + right_area[b + 1] * right_count[b + 1];
      if (cost < best_cost) best_cost = cost, best_axis = axis, best_split = b;
    }
  }
  size_t mid;
  if (best_axis < 0) {
    mid = begin + count / 2;  // coincident centroids: any split is as good
  } else {
    const float lo = centroids.min()[best_axis], extent = centroids.max()[best_axis] - lo;
    auto it = std::partition(ids.begin() + begin, ids.begin() + end, [&](uint32_t id) {
      return std::min(kBins - 1, int((boxes[id].center()[best_axis] - lo) / extent * kBins)) <=
             best_split;
    });
    mid = size_t(it - ids.begin());
    if (mid == begin || mid == end) mid = begin + count / 2;
  }
  build(begin, mid, boxes, leaf_size);
  const uint32_t right = build(mid, end, boxes, leaf_size);
  Node& n = nodes[index];
  for (int a = 0; a < 3; ++a) n.lo[a] = bounds.min()[a], n.hi[a] = bounds.max()[a];
  n.first = right;
  n.count = 0;
  return index;
}

namespace {

// Visits the leaves of `tree` that a ray may reach, nearest first, calling
// `test(item, t_min, t_max, t)` on each of their items; a test that returns true has found a hit
// at t < t_max, and t_max shrinks to it. kAnyHit stops at the first hit.
template <bool kAnyHit, class Test>
bool walk(const BoxTree& tree, const float o[3], const float d[3], float t_min, float t_max,
          Test&& test) {
  if (tree.nodes.empty()) return false;
  const float inv[3] = {1.0f / d[0], 1.0f / d[1], 1.0f / d[2]};
  struct Entry {
    uint32_t node;
    float t;
  };
  Entry stack[64];
  int top = 0;
  bool found = false;
  if (slab_entry(tree.nodes[0].lo, tree.nodes[0].hi, o, inv, t_min, t_max) == kInf) return false;
  uint32_t node = 0;
  for (;;) {
    const BoxTree::Node& n = tree.nodes[node];
    if (n.count) {
      for (uint32_t i = n.first; i < n.first + n.count; ++i) {
        float t;
        if (!test(tree.order[i], t_min, t_max, t)) continue;
        if (kAnyHit) return true;
        found = true;
        t_max = t;
      }
    } else {
      uint32_t near = node + 1, far = n.first;
      float t_near = slab_entry(tree.nodes[near].lo, tree.nodes[near].hi, o, inv, t_min, t_max);
      float t_far = slab_entry(tree.nodes[far].lo, tree.nodes[far].hi, o, inv, t_min, t_max);
      if (t_far < t_near) std::swap(near, far), std::swap(t_near, t_far);
      if (t_near != kInf) {
        // A tree deeper than the stack (only a pathological mesh) loses far subtrees, never memory.
        if (t_far != kInf && top < 64) stack[top++] = {far, t_far};
        node = near;
        continue;
      }
    }
    for (;;) {  // pop the next subtree that can still hold a nearer hit
      if (top == 0) return found;
      const Entry e = stack[--top];
      if (e.t < t_max) {
        node = e.node;
        break;
      }
    }
  }
}

}  // namespace

// Möller–Trumbore against the mesh's triangles, in the mesh's frame.
bool Bvh::hit_mesh(const MeshTree& m, const float o[3], const float d[3], float t_min, float t_max,
                   float& t, float n[3]) const {
  const Eigen::Vector3f origin(o[0], o[1], o[2]), dir(d[0], d[1], d[2]);
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();
  const bool found =
      walk<false>(m.tree, o, d, t_min, t_max, [&](uint32_t i, float lo, float hi, float& ti) {
        const auto& tri = m.mesh->triangles[i];
        const Eigen::Vector3f& v0 = m.mesh->vertices[tri[0]];
        const Eigen::Vector3f e1 = m.mesh->vertices[tri[1]] - v0,
                              e2 = m.mesh->vertices[tri[2]] - v0;
        const Eigen::Vector3f p = dir.cross(e2);
        const float det = e1.dot(p);
        if (std::abs(det) < 1e-12f) return false;
        const float inv = 1.0f / det;
        const Eigen::Vector3f s = origin - v0;
        const float u = s.dot(p) * inv;
        if (u < 0 || u > 1) return false;
        const Eigen::Vector3f q = s.cross(e1);
        const float v = dir.dot(q) * inv;
        if (v < 0 || u + v > 1) return false;
        ti = e2.dot(q) * inv;
        if (!(ti > lo && ti < hi)) return false;
        normal = e1.cross(e2);
        t = ti;
        return true;
      });
  if (!found) return false;
  normal.normalize();
  if (normal.dot(dir) > 0) normal = -normal;
  n[0] = normal.x(), n[1] = normal.y(), n[2] = normal.z();
  return true;
}

bool Bvh::hit_shape(const Shape& s, const float o[3], const float d[3], float t_min, float t_max,
                    float& t, float n[3]) const {
  const float ox = o[0] - s.center[0], oy = o[1] - s.center[1], oz = o[2] - s.center[2];
  if (s.kind == Primitive::Shape::mesh) {
    // Into the mesh's frame: rotation by -yaw, then the half extents scaled to 1. An affine map
    // of origin and direction alike keeps t; normals go through the inverse transpose.
    const float lo[3] = {(s.cos_yaw * ox + s.sin_yaw * oy) / s.half[0],
                         (-s.sin_yaw * ox + s.cos_yaw * oy) / s.half[1], oz / s.half[2]};
    const float ld[3] = {(s.cos_yaw * d[0] + s.sin_yaw * d[1]) / s.half[0],
                         (-s.sin_yaw * d[0] + s.cos_yaw * d[1]) / s.half[1], d[2] / s.half[2]};
    float mn[3];
    if (!hit_mesh(meshes_[size_t(s.mesh)], lo, ld, t_min, t_max, t, mn)) return false;
    const Eigen::Vector3f ln =
        Eigen::Vector3f(mn[0] / s.half[0], mn[1] / s.half[1], mn[2] / s.half[2]).normalized();
    n[0] = s.cos_yaw * ln[0] - s.sin_yaw * ln[1];
    n[1] = s.sin_yaw * ln[0] + s.cos_yaw * ln[1];
    n[2] = ln[2];
    return true;
  }
  if (s.kind == Primitive::Shape::box) {
    // Into the box frame (rotation by -yaw).
    const float lo[3] = {s.cos_yaw * ox + s.sin_yaw * oy, -s.sin_yaw * ox + s.cos_yaw * oy, oz};
    const float ld[3] = {s.cos_yaw * d[0] + s.sin_yaw * d[1], -s.sin_yaw * d[0] + s.cos_yaw * d[1],
                         d[2]};
    float t_near = -kInf, t_far = kInf;
    int axis = 0;
    for (int a = 0; a < 3; ++a) {
      const float inv = 1.0f / ld[a];
      float t0 = (-s.half[a] - lo[a]) * inv, t1 = (s.half[a] - lo[a]) * inv;
      if (t0 > t1) std::swap(t0, t1);
      if (t0 > t_near) t_near = t0, axis = a;
      if (t1 < t_far) t_far = t1;
    }
    if (!(t_near <= t_far) || t_near <= t_min || t_near >= t_max) return false;
    float ln[3] = {0, 0, 0};
    ln[axis] = ld[axis] > 0 ? -1.0f : 1.0f;
    n[0] = s.cos_yaw * ln[0] - s.sin_yaw * ln[1];
    n[1] = s.sin_yaw * ln[0] + s.cos_yaw * ln[1];
    n[2] = ln[2];
    t = t_near;
    return true;
  }
  const float r = s.half[0];
  float side0 = -kInf, side1 = kInf;
  const float a = d[0] * d[0] + d[1] * d[1];
  const float c = ox * ox + oy * oy - r * r;
  if (a < 1e-12f) {
    if (c > 0) return false;
  } else {
    const float b = ox * d[0] + oy * d[1];  // half of the usual b
    const float disc = b * b - a * c;
    if (disc < 0) return false;
    const float sq = std::sqrt(disc);
    side0 = (-b - sq) / a;
    side1 = (-b + sq) / a;
  }
  float cap0 = -kInf, cap1 = kInf;
  if (std::abs(d[2]) < 1e-12f) {
    if (std::abs(oz) > s.half[2]) return false;
  } else {
    cap0 = (-s.half[2] - oz) / d[2];
    cap1 = (s.half[2] - oz) / d[2];
    if (cap0 > cap1) std::swap(cap0, cap1);
  }
  const float t_near = std::max(side0, cap0), t_far = std::min(side1, cap1);
  if (!(t_near <= t_far) || t_near <= t_min || t_near >= t_max) return false;
  if (side0 >= cap0) {
    n[0] = (ox + t_near * d[0]) / r;
    n[1] = (oy + t_near * d[1]) / r;
    n[2] = 0;
  } else {
    n[0] = n[1] = 0;
    n[2] = d[2] > 0 ? -1.0f : 1.0f;
  }
  t = t_near;
  return true;
}

template <bool kAnyHit>
bool Bvh::traverse(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_min,
                   float t_max, RayHit* hit) const {
  const float o[3] = {origin.x(), origin.y(), origin.z()};
  const float d[3] = {dir.x(), dir.y(), dir.z()};
  return walk<kAnyHit>(tree_, o, d, t_min, t_max, [&](uint32_t i, float lo, float hi, float& t) {
    float nrm[3];
    if (!hit_shape(shapes_[i], o, d, lo, hi, t, nrm)) return false;
    if (!kAnyHit) {
      hit->t = t;
      hit->primitive = i;
      hit->normal = Eigen::Vector3f(nrm[0], nrm[1], nrm[2]);
    }
    return true;
  });
}

bool Bvh::intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_min,
                    float t_max, RayHit& hit) const {
  return traverse<false>(origin, dir, t_min, t_max, &hit);
}

bool Bvh::occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_min,
                   float t_max) const {
  return traverse<true>(origin, dir, t_min, t_max, nullptr);
}

bool Bvh::contains(const Eigen::Vector3f& p, float margin) const {
  if (tree_.nodes.empty()) return false;
  uint32_t stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top) {
    const uint32_t index = stack[--top];
    const BoxTree::Node& n = tree_.nodes[index];
    if (p.x() < n.lo[0] || p.y() < n.lo[1] || p.z() < n.lo[2] || p.x() > n.hi[0] ||
        p.y() > n.hi[1] || p.z() > n.hi[2])
      continue;
    if (!n.count) {
      if (top + 2 > 64) continue;
      stack[top++] = index + 1;
      stack[top++] = n.first;
      continue;
    }
    for (uint32_t i = n.first; i < n.first + n.count; ++i) {
      const Shape& s = shapes_[tree_.order[i]];
      if (s.kind == Primitive::Shape::mesh) continue;
      const float x = p.x() - s.center[0], y = p.y() - s.center[1], z = p.z() - s.center[2];
      if (std::abs(z) >= s.half[2] - margin) continue;
      if (s.kind == Primitive::Shape::cylinder) {
        const float r = s.half[0] - margin;
        if (r > 0 && x * x + y * y < r * r) return true;
      } else {
        const float lx = s.cos_yaw * x + s.sin_yaw * y, ly = -s.sin_yaw * x + s.cos_yaw * y;
        if (std::abs(lx) < s.half[0] - margin && std::abs(ly) < s.half[1] - margin) return true;
      }
    }
  }
  return false;
}

}  // namespace hida::sim
