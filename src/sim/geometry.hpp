// Ray casting against the simulator's primitives (upright boxes, vertical cylinders, triangle
// meshes) through bounding volume hierarchies: one over the primitives, and one per distinct
// mesh in the mesh's own frame (a model placed many times is built once). Single precision: at
// room scale float is exact to ~1 µm.
#pragma once

#include <cstdint>
#include <vector>
#include <Eigen/Core>

#include "hida/sim/sim.hpp"

namespace hida::sim {

struct RayHit {
  float t = 0;             // distance along the (not necessarily unit) direction
  uint32_t primitive = 0;  // index into the primitive list the Bvh was built from
  Eigen::Vector3f normal;  // world, unit, facing against the ray
};

// A binned-SAH tree over axis-aligned boxes. Invariant: node 0 is the root; an inner node's
// left child is the next node and its right child is `first`; a leaf holds order[first ..
// first + count).
struct BoxTree {
  struct Node {
    float lo[3], hi[3];
    uint32_t first;
    uint32_t count;  // 0 = inner node
  };
  std::vector<Node> nodes;
  std::vector<uint32_t> order;

  explicit BoxTree(const std::vector<Eigen::AlignedBox3f>& boxes, uint32_t leaf_size);

 private:
  uint32_t build(size_t begin, size_t end, const std::vector<Eigen::AlignedBox3f>& boxes,
                 uint32_t leaf_size);
};

class Bvh {
 public:
  explicit Bvh(const std::vector<Primitive>& primitives);

  // Nearest hit with t in (t_min, t_max).
  bool intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_min,
                 float t_max, RayHit& hit) const;
  // Any hit with t in (t_min, t_max) (shadow rays).
  bool occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_min,
                float t_max) const;
  // True if `p` lies strictly inside some box or cylinder (by more than `margin`). Meshes are
  // surfaces: nothing is inside them.
  bool contains(const Eigen::Vector3f& p, float margin) const;

 private:
  struct Shape {  // a primitive in intersection-friendly form
    float center[3], half[3], cos_yaw, sin_yaw;
    Primitive::Shape kind;
    int32_t mesh;  // index into meshes_, or -1
  };
  struct MeshTree {
    const TriangleMesh* mesh;
    BoxTree tree;
  };
  template <bool kAnyHit>
  bool traverse(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_min, float t_max,
                RayHit* hit) const;
  bool hit_shape(const Shape& s, const float o[3], const float d[3], float t_min, float t_max,
                 float& t, float n[3]) const;
  bool hit_mesh(const MeshTree& m, const float o[3], const float d[3], float t_min, float t_max,
                float& t, float n[3]) const;

  std::vector<Shape> shapes_;
  std::vector<MeshTree> meshes_;
  BoxTree tree_;
};

// Axis-aligned bounds of a primitive in the world.
Eigen::AlignedBox3f primitive_bounds(const Primitive& p);

}  // namespace hida::sim
