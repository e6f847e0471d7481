// The procedural furniture of hida::sim: each ScanNet class as a few upright boxes and cylinders
// at realistic sizes, with materials. RoomBuilder (room.cpp) places them, or catalogue models in
// their boxes.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>
#include <Eigen/Geometry>

#include "sim/geometry.hpp"
#include "sim/random.hpp"

namespace hida::sim {

// The walls of every room (RoomBuilder::make_shell) are this thick.
inline constexpr double kWallThickness = 0.12;

}  // namespace hida::sim

namespace hida::sim::design {

struct Material {
  std::array<uint8_t, 3> albedo{180, 180, 180};
  float ir = 0.7f;
  bool specular = false;
};

inline Material mat(int r, int g, int b, float ir = 0.7f, bool specular = false) {
  return {{uint8_t(r), uint8_t(g), uint8_t(b)}, ir, specular};
}

inline const Material kWhite = mat(236, 234, 230, 0.85f), kBlack = mat(28, 28, 30, 0.05f),
                      kChrome = mat(205, 205, 210, 0.6f, true), kSteel = mat(150, 150, 155, 0.5f),
                      kCeramic = mat(242, 242, 240, 0.8f), kGlass = mat(160, 185, 200, 0.05f, true),
                      kCardboard = mat(176, 136, 92, 0.65f);

inline Material wood(Rng& rng) {
  switch (rng.integer(0, 3)) {
    case 0: return mat(196, 156, 106, 0.65f);
    case 1: return mat(146, 98, 62, 0.5f);
    case 2: return mat(86, 58, 40, 0.25f);
    default: return mat(225, 215, 195, 0.75f);  // painted / laminate
  }
}

inline Material fabric(Rng& rng) {
  static const int kColours[][3] = {{122, 34, 38}, {44, 62, 112},   {92, 92, 98}, {152, 140, 118},
                                    {62, 102, 72}, {204, 184, 152}, {30, 30, 34}, {170, 90, 40}};
  const auto& c = kColours[rng.integer(0, 7)];
  const bool black = c[0] < 40;
  return mat(c[0], c[1], c[2], black ? 0.05f : float(rng.uniform(0.4, 0.7)));
}

// One solid of an object, in the object's frame (origin on the floor under the footprint
// centre, +x the object's front, z up).
struct Part {
  Primitive::Shape shape;
  Eigen::Vector3d center, half;
  Material material;
  std::shared_ptr<const TriangleMesh> mesh = nullptr;  // Shape::mesh: in [-1, 1]^3, scaled by half
};

inline Part box(double cx, double cy, double z0, double sx, double sy, double sz,
                const Material& m) {
  return {Primitive::Shape::box, {cx, cy, z0 + sz / 2}, {sx / 2, sy / 2, sz / 2}, m};
}
inline Part cylinder(double cx, double cy, double z0, double radius, double height,
                     const Material& m) {
  return {Primitive::Shape::cylinder, {cx, cy, z0 + height / 2}, {radius, radius, height / 2}, m};
}

struct Design {
  std::string class_name;
  int32_t nyu40 = 0;
  std::vector<Part> parts;
  bool solid = true;  // false: a keep-clear volume only (space in front of a door, a window)
  // The catalogue class that may stand in for this design, 0 for none (built into something,
  // like a kitchen sink, or thin in the catalogues, like curtains and pictures).
  int32_t catalogue_nyu40 = -1;  // -1: the design's own class

  Eigen::AlignedBox3d bounds() const {
    Eigen::AlignedBox3d b;
    for (const Part& p : parts) b.extend(p.center - p.half), b.extend(p.center + p.half);
    return b;
  }
};

struct DeskSize {
  double depth, knee_y, knee_width;  // the free space under the top, where a chair tucks in
};

// ---- the designs: one per class, in the object frame of Part --------------------------------

Design chair(Rng& rng, bool armchair_ok = true);
Design table(Rng& rng, double length, double width, double height);
Design round_table(Rng& rng, double radius);
Design desk(Rng& rng, DeskSize& size);
Design bed(Rng& rng, double& width_out);
Design sofa(Rng& rng, double& depth_out);
Design bookshelf(Rng& rng, double max_height);
Design cabinet(Rng& rng, double w, double depth, double h);
Design otherfurniture(Rng& rng);
Design nightstand(Rng& rng);
Design refrigerator(Rng& rng);
Design toilet(Rng& rng);
Design pedestal_sink(Rng& rng);
Design kitchen_sink(Rng& rng, double counter_top);
Design bathtub(Rng& rng, double& length_out, double& depth_out);
Design shower_curtain(Rng& rng, double length);
Design curtain(double width, double height, const Material& m);
Design picture(Rng& rng);
Design counter_top(Rng& rng, double length, double depth, double height);
Design door_leaf(Rng& rng, double width, double height);
Design keep_clear(double sx, double sy, double z0, double sz, double cx = 0);

}  // namespace hida::sim::design
