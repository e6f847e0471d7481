// The room's shell: footprint, walls with their openings, floor, ceiling, door leaf, corridor and
// window panes (RoomBuilder::make_shell and its parts).
#include <numbers>
#include <algorithm>
#include <cmath>

#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "sim/room_builder.hpp"

namespace hida::sim::room_builder {

// ---- shell ---------------------------------------------------------------------------------

// The parts below run in this order, drawing from rng_ in it: the same seed, the same room.
void RoomBuilder::make_shell() {
  choose_footprint();
  make_edges();
  choose_surfaces();
  const Doorway door = place_doorway();
  const std::vector<std::pair<size_t, Edge::Opening>> windows = choose_windows();
  add_floor_and_ceiling();
  add_walls();
  add_window_panes(windows);
  add_door_leaf(door);
}

// Kind, size and footprint (a rectangle, or an L for larger rooms), counter-clockwise.
void RoomBuilder::choose_footprint() {
  static const char* kKinds[] = {"bathroom", "bedroom", "kitchen", "living room", "office"};
  room_.kind = kKinds[rng_.integer(0, 4)];
  double lo = 3.0, hi = 5.5;
  if (room_.kind == "bathroom") lo = 2.5, hi = 3.8;
  if (room_.kind == "living room" || room_.kind == "office") lo = 4.0, hi = 9.0;
  const double W = rng_.uniform(lo, hi), D = rng_.uniform(lo, hi);
  room_.ceiling_height = rng_.uniform(2.4, 3.0);
  auto& fp = room_.footprint;
  if (room_.kind != "bathroom" && std::min(W, D) >= 4.0 && rng_.chance(0.4)) {
    const double cw = W * rng_.uniform(0.3, 0.45), cd = D * rng_.uniform(0.3, 0.45);
    if (rng_.chance(0.5)) fp = {{0, 0}, {W, 0}, {W, D - cd}, {W - cw, D - cd}, {W - cw, D}, {0, D}};
    else fp = {{0, 0}, {W, 0}, {W, D}, {cw, D}, {cw, D - cd}, {0, D - cd}};
  } else {
    fp = {{0, 0}, {W, 0}, {W, D}, {0, D}};
  }
}

// The footprint's edges, with their inward normals and convex corners, and the floor area.
void RoomBuilder::make_edges() {
  const auto& fp = room_.footprint;
  const size_t n = fp.size();
  for (size_t i = 0; i < n; ++i)
    area_ += 0.5 * (fp[i].x() * fp[(i + 1) % n].y() - fp[(i + 1) % n].x() * fp[i].y());
  for (size_t i = 0; i < n; ++i) {
    Edge e;
    e.a = fp[i];
    e.b = fp[(i + 1) % n];
    e.length = (e.b - e.a).norm();
    e.dir = (e.b - e.a) / e.length;
    e.inward = {-e.dir.y(), e.dir.x()};
    auto convex = [&](size_t v) {  // left turn at vertex v of a counter-clockwise polygon
      const Eigen::Vector2d d0 = fp[v] - fp[(v + n - 1) % n], d1 = fp[(v + 1) % n] - fp[v];
      return d0.x() * d1.y() - d0.y() * d1.x() > 0;
    };
    e.convex_a = convex(i);
    e.convex_b = convex((i + 1) % n);
    edges_.push_back(e);
  }
}

// Wall paint and floor covering.
void RoomBuilder::choose_surfaces() {
  static const int kPaints[][3] = {
      {238, 236, 228}, {226, 218, 200}, {205, 218, 226}, {222, 206, 200}, {210, 224, 205}};
  const auto& pc = kPaints[rng_.integer(0, 4)];
  wall_m_ = mat(pc[0], pc[1], pc[2], 0.8f);
  const bool wet = room_.kind == "bathroom" || room_.kind == "kitchen";
  floor_m_ = wet ? mat(206, 204, 196, 0.7f) : (rng_.chance(0.3) ? fabric(rng_) : wood(rng_));
  if (floor_m_.ir < 0.2f) floor_m_.ir = 0.2f;  // a black carpet would leave no floor at all
}

// The door opening in edge 0; the wearer stands just inside it.
RoomBuilder::Doorway RoomBuilder::place_doorway() {
  Edge& door_edge = edges_[0];
  Doorway d;
  d.width = rng_.uniform(0.8, 0.95);
  d.s0 = rng_.uniform(0.25, door_edge.length - d.width - 0.25);
  door_edge.openings.push_back({d.s0, d.s0 + d.width, 0, d.height});
  const Eigen::Vector2d stand =
      door_edge.a + door_edge.dir * (d.s0 + d.width / 2) + door_edge.inward * 0.4;
  d.face = std::atan2(door_edge.inward.y(), door_edge.inward.x());
  room_.doorway = Eigen::Translation3d(stand.x(), stand.y(), 0) *
                  Eigen::AngleAxisd(d.face, Eigen::Vector3d::UnitZ());
  return d;
}

// Windows on the other walls, none closer than 0.4 m to another opening.
std::vector<std::pair<size_t, Edge::Opening>> RoomBuilder::choose_windows() {
  const size_t n = edges_.size();
  const double H = room_.ceiling_height;
  const int windows = room_.kind == "bathroom" ? rng_.integer(0, 1) : rng_.integer(1, 3);
  std::vector<std::pair<size_t, Edge::Opening>> window_list;
  for (int w = 0, tries = 0; w < windows && tries < 40; ++tries) {
    const size_t ei = size_t(rng_.integer(1, int(n) - 1));
    Edge& e = edges_[ei];
    if (e.length < 1.6) continue;
    const double width = rng_.uniform(0.8, std::min(2.0, e.length - 0.8));
    const double s0 = rng_.uniform(0.4, e.length - width - 0.4);
    const double sill = room_.kind == "bathroom"  ? rng_.uniform(1.3, 1.5)
                        : room_.kind == "kitchen" ? rng_.uniform(1.0, 1.15)
                                                  : rng_.uniform(0.75, 1.0);
    const double top = std::min(H - 0.25, rng_.uniform(2.0, 2.3));
    bool clash = false;
    for (const auto& o : e.openings) clash |= s0 < o.s1 + 0.4 && o.s0 < s0 + width + 0.4;
    if (clash) continue;
    e.openings.push_back({s0, s0 + width, sill, top});
    window_list.push_back({ei, e.openings.back()});
    ++w;
  }
  return window_list;
}

// Floor and ceiling slabs over the bounding rectangle (walls hide what lies outside).
void RoomBuilder::add_floor_and_ceiling() {
  const double H = room_.ceiling_height;
  Eigen::AlignedBox2d fb;
  for (const auto& p : room_.footprint) fb.extend(p);
  const double T = kWallThickness;
  const Eigen::Vector2d fc = fb.center(), fh = fb.sizes() / 2 + Eigen::Vector2d(T, T);
  const int floor_id =
      new_instance("floor", kNyuFloor, {fc.x(), fc.y(), -0.05}, {fh.x(), fh.y(), 0.05}, 0);
  add_primitive(Primitive::Shape::box, {fc.x(), fc.y(), -0.05}, {fh.x(), fh.y(), 0.05}, 0, floor_id,
                kNyuFloor, floor_m_);
  const int ceil_id =
      new_instance("ceiling", kNyuCeiling, {fc.x(), fc.y(), H + 0.05}, {fh.x(), fh.y(), 0.05}, 0);
  add_primitive(Primitive::Shape::box, {fc.x(), fc.y(), H + 0.05}, {fh.x(), fh.y(), 0.05}, 0,
                ceil_id, kNyuCeiling, kWhite);
}

// Walls: one instance per edge, pieces around the openings, no two overlapping. A wall runs
// on past its end vertex when that corner is convex (closing the corner), and starts one
// thickness late at the L's inner corner (where the previous wall already fills the corner).
void RoomBuilder::add_walls() {
  const double T = kWallThickness, H = room_.ceiling_height;
  for (Edge& e : edges_) {
    const double ext_a = e.convex_a ? 0 : -T, ext_b = e.convex_b ? T : 0;
    const double yaw = std::atan2(e.dir.y(), e.dir.x());
    const double s_lo = -ext_a, s_hi = e.length + ext_b;
    const Eigen::Vector2d mid = e.a + e.dir * ((s_lo + s_hi) / 2) - e.inward * (T / 2);
    const int id = new_instance("wall", kNyuWall, {mid.x(), mid.y(), H / 2},
                                {(s_hi - s_lo) / 2, T / 2, H / 2}, yaw);
    auto piece = [&](double s0, double s1, double z0, double z1) {
      if (s1 - s0 < 1e-6 || z1 - z0 < 1e-6) return;
      const Eigen::Vector2d c = e.a + e.dir * ((s0 + s1) / 2) - e.inward * (T / 2);
      add_primitive(Primitive::Shape::box, {c.x(), c.y(), (z0 + z1) / 2},
                    {(s1 - s0) / 2, T / 2, (z1 - z0) / 2}, yaw, id, kNyuWall, wall_m_);
    };
    std::sort(e.openings.begin(), e.openings.end(),
              [](const auto& x, const auto& y) { return x.s0 < y.s0; });
    double s = s_lo;
    for (const auto& o : e.openings) {
      piece(s, o.s0, 0, H);
      piece(o.s0, o.s1, 0, o.z0);
      piece(o.s0, o.s1, o.z1, H);
      s = o.s1;
    }
    piece(s, s_hi, 0, H);
  }
}

// Window panes (recessed in the wall) with frames, curtains, and a keep-clear zone in front.
void RoomBuilder::add_window_panes(const std::vector<std::pair<size_t, Edge::Opening>>& windows) {
  const double H = room_.ceiling_height;
  for (const auto& [ei, o] : windows) {
    const Edge& e = edges_[ei];
    const double yaw = std::atan2(e.inward.y(), e.inward.x());
    const double w = o.s1 - o.s0, h = o.z1 - o.z0;
    const Eigen::Vector2d c = e.a + e.dir * ((o.s0 + o.s1) / 2) - e.inward * 0.04;
    const int id =
        new_instance("window", 9, {c.x(), c.y(), (o.z0 + o.z1) / 2}, {0.03, w / 2, h / 2}, yaw);
    const double cy = std::cos(yaw), sy = std::sin(yaw);
    auto local = [&](double lx, double ly, double z, double sx, double sy_, double sz,
                     const Material& m) {
      const Eigen::Vector2d p = c + Eigen::Vector2d(cy * lx - sy * ly, sy * lx + cy * ly);
      add_primitive(Primitive::Shape::box, {p.x(), p.y(), z}, {sx / 2, sy_ / 2, sz / 2}, yaw, id, 9,
                    m);
    };
    local(0, 0, (o.z0 + o.z1) / 2, 0.01, w - 0.1, h - 0.1, kGlass);
    local(0, 0, o.z0 + 0.025, 0.06, w, 0.05, kWhite);
    local(0, 0, o.z1 - 0.025, 0.06, w, 0.05, kWhite);
    for (int sgn : {-1, 1})
      local(0, sgn * (w / 2 - 0.025), (o.z0 + o.z1) / 2, 0.06, 0.05, h - 0.1, kWhite);
    if (rng_.chance(0.5)) room_.sunlit_windows.push_back(id);
    if (room_.kind != "bathroom" && room_.kind != "kitchen" &&
        rng_.chance(0.7)) {  // curtains either side
      const Material cm = fabric(rng_);
      const double cwid = rng_.uniform(0.3, 0.5), ch = std::min(H - 0.05, o.z1 + 0.2);
      for (int sgn : {-1, 1}) {
        const double s = sgn < 0 ? o.s0 - cwid / 2 + 0.1 : o.s1 + cwid / 2 - 0.1;
        if (s - cwid / 2 < 0.05 || s + cwid / 2 > e.length - 0.05) continue;
        const Eigen::Vector2d p = e.a + e.dir * s + e.inward * 0.1;
        const Group g{{curtain(cwid, ch, cm), 0, 0, 0, 0}};
        if (fits(volumes(g, p.x(), p.y(), yaw), 0.0)) commit(g, p.x(), p.y(), yaw);
      }
    }
    occupied_.push_back(
        {e.a + e.dir * ((o.s0 + o.s1) / 2) + e.inward * 0.2, {0.2, w / 2}, yaw, o.z0, o.z1});
  }
}

// The door leaf stands open against the room side, hinged at one jamb; a corridor behind it,
// and the wearer's spot and the way in kept clear.
void RoomBuilder::add_door_leaf(const Doorway& d) {
  const Edge& door_edge = edges_[0];
  const double H = room_.ceiling_height;
  const bool hinge_low = rng_.chance(0.5);
  const double hinge_s = hinge_low ? d.s0 - 0.02 : d.s0 + d.width + 0.02;
  const Eigen::Vector2d hinge =
      door_edge.a + door_edge.dir * hinge_s + door_edge.inward * (d.width / 2);
  const double leaf_yaw =
      std::atan2(door_edge.dir.y(), door_edge.dir.x()) * 1.0 + (hinge_low ? 0 : std::numbers::pi);
  commit({{door_leaf(rng_, d.width, d.height - 0.02), 0, 0, 0, 0}}, hinge.x(), hinge.y(), leaf_yaw);
  make_corridor(door_edge, d.s0, d.s0 + d.width);
  // Keep the wearer's spot and the way in clear.
  const Eigen::Vector2d zone =
      door_edge.a + door_edge.dir * (d.s0 + d.width / 2) + door_edge.inward * 0.85;
  occupied_.push_back({zone, {0.85, std::max(0.85, d.width / 2 + 0.35)}, d.face, 0, H});
}

// A short corridor behind the door, so that turning round shows walls instead of nothing.
void RoomBuilder::make_corridor(const Edge& e, double s0, double s1) {
  const double T = kWallThickness, H = room_.ceiling_height, depth = 1.5;
  const double yaw = std::atan2(e.dir.y(), e.dir.x());
  const double lo = s0 - 1.6, hi = s1 + 1.6;
  auto slab = [&](const char* name, int32_t nyu, double a0, double a1, double n0, double n1,
                  double z0, double z1, const Material& m) {
    // a: along the edge, n: along the inward normal (negative = outside the room).
    const Eigen::Vector2d c = e.a + e.dir * ((a0 + a1) / 2) + e.inward * ((n0 + n1) / 2);
    const Eigen::Vector3d center(c.x(), c.y(), (z0 + z1) / 2),
        half((a1 - a0) / 2, (n1 - n0) / 2, (z1 - z0) / 2);
    const int id = new_instance(name, nyu, center, half, yaw);
    add_primitive(Primitive::Shape::box, center, half, yaw, id, nyu, m);
  };
  slab("floor", kNyuFloor, lo - T, hi + T, -T - depth - T, -T, -0.1, 0, floor_m_);
  slab("ceiling", kNyuCeiling, lo - T, hi + T, -T - depth - T, -T, H, H + 0.1, kWhite);
  slab("wall", kNyuWall, lo - T, hi + T, -T - depth - T, -T - depth, 0, H, wall_m_);
  slab("wall", kNyuWall, lo - T, lo, -T - depth, -T, 0, H, wall_m_);
  slab("wall", kNyuWall, hi, hi + T, -T - depth, -T, 0, H, wall_m_);
}

}  // namespace hida::sim::room_builder
