// The room generator's builder (room.cpp: placement, catalogue furniture, furnishing;
// room_shell.cpp: walls, floor, ceiling, door and windows). Internal to hida::sim.
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "hida/sim/sim.hpp"
#include "sim/designs.hpp"
#include "sim/furniture.hpp"
#include "sim/geometry.hpp"
#include "sim/random.hpp"

namespace hida::sim::room_builder {

using namespace design;

// A member of a group, posed in the group's frame (+x away from the wall for wall groups).
struct Member {
  Design design;
  double x = 0, y = 0, yaw = 0, z = 0;
};
using Group = std::vector<Member>;

// An object with free floor in front of it (one sits on a toilet, opens a fridge).
inline Group with_clearance(const Design& d, double depth) {
  const Eigen::AlignedBox3d b = d.bounds();
  return {{d, 0, 0, 0, 0},
          {keep_clear(depth, b.sizes().y(), 0, 1.0, b.max().x() + depth / 2), 0, 0, 0, 0}};
}

// An upright oriented box: what collision checks compare.
struct Volume {
  Eigen::Vector2d center, half;
  double yaw = 0, z0 = 0, z1 = 0;
};

inline bool overlap(const Volume& a, const Volume& b, double margin) {
  if (a.z1 <= b.z0 || b.z1 <= a.z0) return false;
  const Eigen::Vector2d axes[4] = {{std::cos(a.yaw), std::sin(a.yaw)},
                                   {-std::sin(a.yaw), std::cos(a.yaw)},
                                   {std::cos(b.yaw), std::sin(b.yaw)},
                                   {-std::sin(b.yaw), std::cos(b.yaw)}};
  const Eigen::Vector2d d = b.center - a.center;
  for (const Eigen::Vector2d& axis : axes) {  // separating axis theorem
    const double ra =
        a.half.x() * std::abs(axis.dot(axes[0])) + a.half.y() * std::abs(axis.dot(axes[1]));
    const double rb =
        b.half.x() * std::abs(axis.dot(axes[2])) + b.half.y() * std::abs(axis.dot(axes[3]));
    if (std::abs(d.dot(axis)) >= ra + rb + margin) return false;
  }
  return true;
}

struct Edge {
  Eigen::Vector2d a, b, dir, inward;
  double length;
  bool convex_a, convex_b;
  struct Opening {
    double s0, s1, z0, z1;
  };
  std::vector<Opening> openings;
};

class RoomBuilder {
 public:
  RoomBuilder(uint64_t seed, Furniture furniture)
      : rng_(mix(seed, 0x524f4f4d /* ROOM */)),
        cad_rng_(mix(seed, 0x434144 /* CAD */)),
        catalogue_(furniture == Furniture::catalogue ? &FurnitureCatalogue::installed() : nullptr) {
  }
  Room build();

 private:
  int new_instance(const std::string& class_name, int32_t nyu40, const Eigen::Vector3d& center,
                   const Eigen::Vector3d& half, double yaw);
  void add_primitive(Primitive::Shape shape, const Eigen::Vector3d& c, const Eigen::Vector3d& h,
                     double yaw, int instance, int32_t nyu40, const Material& m,
                     std::shared_ptr<const TriangleMesh> mesh = nullptr);
  // `d`, or a catalogue model of its class scaled into its box (catalogue furniture only).
  Design from_catalogue(const Design& d);
  // Small catalogue objects of classes outside the benchmark on the tops of furniture and on
  // the floor, labelled as ScanNet labels them.
  void add_catalogue_clutter();
  // World volumes of a group's members at pose (x, y, yaw).
  std::vector<Volume> volumes(const Group& g, double x, double y, double yaw) const;
  bool fits(const std::vector<Volume>& vs, double margin) const;
  void commit(const Group& g, double x, double y, double yaw);
  bool place(const Group& g, double x, double y, double yaw, double margin);
  bool place_against_wall(const Group& g, int tries, bool corner_first = false,
                          double margin = 0.03, double gap = 0.01);
  bool place_free(const Group& g, int tries, double margin);

  // The door opening in edge 0 (place_doorway) that the leaf and corridor are built around.
  struct Doorway {
    double s0 = 0, width = 0, height = 2.05;  // along edge 0, metres
    double face = 0;                          // yaw of the wearer standing inside it
  };
  void make_shell();
  void choose_footprint();
  void make_edges();
  void choose_surfaces();
  Doorway place_doorway();
  std::vector<std::pair<size_t, Edge::Opening>> choose_windows();
  void add_floor_and_ceiling();
  void add_walls();
  void add_window_panes(const std::vector<std::pair<size_t, Edge::Opening>>& windows);
  void add_door_leaf(const Doorway& d);
  void make_corridor(const Edge& e, double s0, double s1);
  void furnish();
  void furnish_bathroom();
  void furnish_bedroom();
  void furnish_kitchen();
  void furnish_living_room();
  void furnish_office();
  // More furniture in bigger rooms: n plus one per `per_m2` square metres of floor.
  int by_area(int n, double per_m2) const { return n + int(area_ / per_m2); }
  void add_clutter(int n);
  void add_pictures(int n);
  Group desk_with_chair();
  Group table_with_chairs(double length, double width, bool round);

  Rng rng_;
  Rng cad_rng_;  // every catalogue choice, so that the layout does not depend on them
  const FurnitureCatalogue* catalogue_;
  Room room_;
  std::vector<Edge> edges_;
  std::vector<Volume> occupied_;
  int next_instance_ = 1;
  Material wall_m_, floor_m_;
  double area_ = 0;
};

}  // namespace hida::sim::room_builder
