// Ray casting against the simulator's primitives (upright boxes, vertical cylinders) through a
// bounding volume hierarchy. Single precision: at room scale float is exact to ~1 µm.
#pragma once

#include <cstdint>
#include <vector>
#include <Eigen/Core>

#include "hida/sim/sim.hpp"

namespace hida::sim {

struct RayHit {
  float t = 0;               // distance along the (not necessarily unit) direction
  uint32_t primitive = 0;    // index into the primitive list the Bvh was built from
  Eigen::Vector3f normal;    // world, unit, facing against the ray
};

class Bvh {
 public:
  explicit Bvh(const std::vector<Primitive>& primitives);

  // Nearest hit with t in (t_min, t_max).
  bool intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_min, float t_max,
                 RayHit& hit) const;
  // Any hit with t in (t_min, t_max) (shadow rays).
  bool occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_min, float t_max) const;
  // True if `p` lies strictly inside some primitive (by more than `margin`).
  bool contains(const Eigen::Vector3f& p, float margin) const;

 private:
  struct Shape {  // a primitive in intersection-friendly form
    float center[3], half[3], cos_yaw, sin_yaw;
    bool cylinder;
  };
  struct Node {
    float lo[3], hi[3];
    uint32_t first;  // leaf: first index into order_; inner: right child (left is this + 1)
    uint32_t count;  // 0 = inner node
  };
  template <bool kAnyHit>
  bool traverse(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_min, float t_max,
                RayHit* hit) const;
  static bool hit_shape(const Shape& s, const float o[3], const float d[3], float t_min, float t_max,
                        float& t, float n[3]);
  uint32_t build(std::vector<uint32_t>& ids, size_t begin, size_t end, const std::vector<Eigen::AlignedBox3f>& boxes);

  std::vector<Shape> shapes_;
  std::vector<Node> nodes_;
  std::vector<uint32_t> order_;
};

// Axis-aligned bounds of a primitive in the world.
Eigen::AlignedBox3f primitive_bounds(const Primitive& p);

}  // namespace hida::sim
