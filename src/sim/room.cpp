// Procedural furnished rooms. A room is a footprint polygon (rectangle or L) with walls, floor,
// ceiling, a door (with a short corridor behind it), windows, and furniture of the ScanNet
// classes assembled from primitives at realistic sizes. Furniture is placed in groups (a table
// with its chairs tucked in, a bed with its night stands, a kitchen run) and a group is only
// accepted if no member's oriented box overlaps anything already placed.
//
// With catalogue furniture the layout is the same one the seed gives procedurally; then each
// furniture piece is replaced, with its own random stream, by a Sweet Home 3D model of its class
// scaled into the same box (so no placement check changes), and clutter is added on top.
#include <numbers>
#include <algorithm>
#include <cmath>
#include <functional>

#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "sim/room_builder.hpp"

namespace hida::sim {

namespace room_builder {

// ---- placement ---------------------------------------------------------------------------------

int RoomBuilder::new_instance(const std::string& class_name, int32_t nyu40,
                              const Eigen::Vector3d& center, const Eigen::Vector3d& half,
                              double yaw) {
  const int id = next_instance_++;
  room_.objects.push_back({id, nyu40, class_name, center, half, yaw});
  return id;
}

void RoomBuilder::add_primitive(Primitive::Shape shape, const Eigen::Vector3d& c,
                                const Eigen::Vector3d& h, double yaw, int instance, int32_t nyu40,
                                const Material& m, std::shared_ptr<const TriangleMesh> mesh) {
  Primitive p;
  p.shape = shape;
  p.center = c;
  p.half_extents = h;
  p.yaw = yaw;
  p.instance_id = instance;
  p.nyu40_id = nyu40;
  p.albedo = m.albedo;
  p.ir_reflectivity = m.ir;
  p.specular = m.specular;
  p.mesh = std::move(mesh);
  room_.primitives.push_back(p);
}

std::vector<Volume> RoomBuilder::volumes(const Group& g, double x, double y, double yaw) const {
  std::vector<Volume> out;
  const double c = std::cos(yaw), s = std::sin(yaw);
  for (const Member& m : g) {
    const Eigen::AlignedBox3d b = m.design.bounds();
    const Eigen::Vector3d bc = b.center(), bh = b.sizes() / 2;
    const double mc = std::cos(m.yaw), ms = std::sin(m.yaw);
    const double gx = m.x + mc * bc.x() - ms * bc.y(), gy = m.y + ms * bc.x() + mc * bc.y();
    Volume v;
    v.center = {x + c * gx - s * gy, y + s * gx + c * gy};
    v.half = bh.head<2>();
    v.yaw = yaw + m.yaw;
    v.z0 = m.z + b.min().z();
    v.z1 = m.z + b.max().z();
    out.push_back(v);
  }
  return out;
}

bool RoomBuilder::fits(const std::vector<Volume>& vs, double margin) const {
  for (const Volume& v : vs) {
    if (v.z1 > room_.ceiling_height - 0.02) return false;
    const Eigen::Vector2d ax(std::cos(v.yaw), std::sin(v.yaw)),
        ay(-std::sin(v.yaw), std::cos(v.yaw));
    for (int sx : {-1, 1})
      for (int sy : {-1, 1})
        if (!room_.contains_xy(v.center + sx * v.half.x() * ax + sy * v.half.y() * ay))
          return false;
    for (const Eigen::Vector2d& corner : room_.footprint) {  // the L's inner corner
      const Eigen::Vector2d d = corner - v.center;
      if (std::abs(d.dot(ax)) < v.half.x() && std::abs(d.dot(ay)) < v.half.y()) return false;
    }
    for (const Volume& o : occupied_)
      if (overlap(v, o, margin)) return false;
  }
  return true;
}

void RoomBuilder::commit(const Group& g, double x, double y, double yaw) {
  const std::vector<Volume> vs = volumes(g, x, y, yaw);
  const double c = std::cos(yaw), s = std::sin(yaw);
  for (size_t i = 0; i < g.size(); ++i) {
    const Member& member = g[i];
    occupied_.push_back(vs[i]);
    if (!member.design.solid) continue;
    Member m = member;
    if (catalogue_) m.design = from_catalogue(member.design);
    const int id =
        new_instance(m.design.class_name, m.design.nyu40,
                     {vs[i].center.x(), vs[i].center.y(), (vs[i].z0 + vs[i].z1) / 2},
                     {vs[i].half.x(), vs[i].half.y(), (vs[i].z1 - vs[i].z0) / 2}, vs[i].yaw);
    const double mc = std::cos(m.yaw), ms = std::sin(m.yaw);
    for (const Part& p : m.design.parts) {
      const double gx = m.x + mc * p.center.x() - ms * p.center.y(),
                   gy = m.y + ms * p.center.x() + mc * p.center.y();
      add_primitive(p.shape, {x + c * gx - s * gy, y + s * gx + c * gy, m.z + p.center.z()}, p.half,
                    yaw + m.yaw, id, m.design.nyu40, p.material, p.mesh);
    }
  }
}

bool RoomBuilder::place(const Group& g, double x, double y, double yaw, double margin) {
  if (!fits(volumes(g, x, y, yaw), margin)) return false;
  commit(g, x, y, yaw);
  return true;
}

bool RoomBuilder::place_against_wall(const Group& g, int tries, bool corner_first, double margin,
                                     double gap) {
  Eigen::AlignedBox2d gb;  // group extent in its own frame
  for (const Volume& v : volumes(g, 0, 0, 0)) {
    const Eigen::Vector2d ax(std::cos(v.yaw), std::sin(v.yaw)),
        ay(-std::sin(v.yaw), std::cos(v.yaw));
    for (int sx : {-1, 1})
      for (int sy : {-1, 1}) gb.extend(v.center + sx * v.half.x() * ax + sy * v.half.y() * ay);
  }
  double total = 0;
  for (const Edge& e : edges_) total += e.length;
  for (int t = 0; t < tries; ++t) {
    double pick = rng_.uniform(0, total);
    size_t ei = 0;
    while (ei + 1 < edges_.size() && pick > edges_[ei].length) pick -= edges_[ei++].length;
    const Edge& e = edges_[ei];
    const double need = gb.max().y() - gb.min().y();
    if (need > e.length) continue;
    // Along the wall the group's +y runs against the wall direction (its +x points inward).
    double s;
    if (corner_first && t < 4)
      s = (t % 2 == 0) ? gb.max().y() + 0.005 : e.length - (-gb.min().y()) - 0.005;
    else s = rng_.uniform(gb.max().y(), e.length + gb.min().y());
    const double yaw = std::atan2(e.inward.y(), e.inward.x());
    const Eigen::Vector2d p = e.a + e.dir * s + e.inward * (gap - gb.min().x());
    if (place(g, p.x(), p.y(), yaw, margin)) return true;
  }
  return false;
}

bool RoomBuilder::place_free(const Group& g, int tries, double margin) {
  const Eigen::AlignedBox3d b = room_.bounds();
  for (int t = 0; t < tries; ++t) {
    const double x = rng_.uniform(b.min().x(), b.max().x()),
                 y = rng_.uniform(b.min().y(), b.max().y());
    const double yaw = rng_.integer(0, 3) * std::numbers::pi / 2 + rng_.uniform(-0.08, 0.08);
    if (place(g, x, y, yaw, margin)) return true;
  }
  return false;
}

// ---- catalogue furniture -------------------------------------------------------------------------

namespace {

// Share of furniture pieces that become catalogue models; the rest stay procedural, which keeps
// shapes the catalogues lack (a desk pedestal, a run of identical units) in the mix.
constexpr double kCatalogueShare = 0.8;
// A model is scaled into a box at most this many times its catalogue size (or 1 / this) on any
// axis: a three-seat sofa is not squeezed into an armchair's box.
constexpr double kStretch = 1.8;

// Per-instance colour variation, as real furniture of one model comes in many finishes.
struct ColourJitter {
  double hue, saturation, value;
};

ColourJitter colour_jitter(Rng& rng) {
  return {rng.uniform(-0.06, 0.06), rng.uniform(0.7, 1.3), rng.uniform(0.75, 1.2)};
}

std::array<uint8_t, 3> jittered(const std::array<float, 3>& rgb, const ColourJitter& j) {
  // RGB -> HSV, shift, back.
  const float r = rgb[0], g = rgb[1], b = rgb[2];
  const float mx = std::max({r, g, b}), mn = std::min({r, g, b}), c = mx - mn;
  float h = 0;
  if (c > 1e-6f)
    h = mx == r ? std::fmod((g - b) / c + 6, 6.0f) : mx == g ? (b - r) / c + 2 : (r - g) / c + 4;
  h = std::fmod(h / 6 + float(j.hue) + 1, 1.0f) * 6;
  const float v = std::clamp(mx * float(j.value), 0.0f, 1.0f);
  const float sat = mx > 0 ? std::clamp(c / mx * float(j.saturation), 0.0f, 1.0f) : 0.0f;
  const float cc = v * sat, x = cc * (1 - std::abs(std::fmod(h, 2.0f) - 1)), m = v - cc;
  float out[3];
  switch (int(h) % 6) {
    case 0: out[0] = cc, out[1] = x, out[2] = 0; break;
    case 1: out[0] = x, out[1] = cc, out[2] = 0; break;
    case 2: out[0] = 0, out[1] = cc, out[2] = x; break;
    case 3: out[0] = 0, out[1] = x, out[2] = cc; break;
    case 4: out[0] = x, out[1] = 0, out[2] = cc; break;
    default: out[0] = cc, out[1] = 0, out[2] = x; break;
  }
  return {uint8_t(std::lround(255 * (out[0] + m))), uint8_t(std::lround(255 * (out[1] + m))),
          uint8_t(std::lround(255 * (out[2] + m)))};
}

Material material_of(const ObjMaterial& m, const ColourJitter& j) {
  Material out;
  out.albedo = jittered(m.diffuse, j);
  if (m.opacity < 0.5f)
    return mat(out.albedo[0], out.albedo[1], out.albedo[2], 0.05f, true);  // glass
  const float luminance =
      (0.2126f * out.albedo[0] + 0.7152f * out.albedo[1] + 0.0722f * out.albedo[2]) / 255;
  out.ir =
      0.05f + 0.8f * luminance;  // dark finishes return little of the laser, as procedural ones
  return out;
}

std::string class_name_of(const FurnitureModel& m) {
  const int c = class_from_nyu40(m.nyu40);
  return c >= 0 ? std::string(kClasses[size_t(c)].name) : m.raw_category;
}

// `model` at `size` (depth, width, height) with its footprint centred on `origin` (on its base).
Design model_design(const FurnitureModel& model, const std::vector<MeshPart>& parts,
                    const Eigen::Vector3d& size, const Eigen::Vector3d& origin, Rng& rng) {
  Design out{class_name_of(model), model.nyu40, {}};
  out.catalogue_nyu40 = 0;
  const ColourJitter j = colour_jitter(rng);
  for (const MeshPart& p : parts)
    out.parts.push_back({Primitive::Shape::mesh, origin + p.center.cwiseProduct(size),
                         p.half.cwiseProduct(size), material_of(p.material, j), p.mesh});
  return out;
}

}  // namespace

Design RoomBuilder::from_catalogue(const Design& d) {
  const int32_t cls = d.catalogue_nyu40 < 0 ? d.nyu40 : d.catalogue_nyu40;
  if (cls <= 0 || d.parts.empty() || !cad_rng_.chance(kCatalogueShare)) return d;
  const Eigen::AlignedBox3d b = d.bounds();
  const Eigen::Vector3d size = b.sizes();
  std::vector<const FurnitureModel*> candidates;
  for (const FurnitureModel* m : catalogue_->with_nyu40(cls)) {
    const Eigen::Vector3d r = size.cwiseQuotient(m->size_m);
    if (r.maxCoeff() <= kStretch && r.minCoeff() >= 1 / kStretch) candidates.push_back(m);
  }
  if (candidates.empty()) return d;
  const FurnitureModel& model =
      *candidates[size_t(cad_rng_.integer(0, int(candidates.size()) - 1))];
  const auto parts = catalogue_->parts(model);
  if (parts->empty()) return d;
  return model_design(model, *parts, size, {b.center().x(), b.center().y(), b.min().z()}, cad_rng_);
}

void RoomBuilder::add_catalogue_clutter() {
  // What ScanNet's annotators call otherprop, lamp, television, box, books, clothes, towel,
  // pillow, bag: ignored by the benchmark, and a quarter of a real room's points.
  static constexpr int32_t kClutter[] = {40, 35, 25, 29, 23, 21, 27, 18, 37};
  std::vector<const FurnitureModel*> small, floor_items;
  for (int32_t nyu : kClutter)
    for (const FurnitureModel* m : catalogue_->with_nyu40(nyu)) {
      const double footprint = std::max(m->size_m.x(), m->size_m.y());
      if (m->elevation_m > 0.05) continue;  // wall-hung or ceiling pieces
      if (m->size_m.z() <= 0.6 && footprint <= 0.7) small.push_back(m);
      else if (m->size_m.z() <= 1.8 && footprint <= 0.9) floor_items.push_back(m);
    }
  if (small.empty()) return;
  auto pick = [&](const std::vector<const FurnitureModel*>& from) -> std::pair<Design, bool> {
    const FurnitureModel& m = *from[size_t(cad_rng_.integer(0, int(from.size()) - 1))];
    const auto parts = catalogue_->parts(m);
    if (parts->empty()) return {Design{}, false};
    return {model_design(m, *parts, m.size_m * cad_rng_.uniform(0.85, 1.15),
                         Eigen::Vector3d::Zero(), cad_rng_),
            true};
  };
  // On tops: tables, desks, counters, cabinets, night stands, beds, sofas, other furniture.
  static constexpr int32_t kSupports[] = {7, 14, 12, 3, 32, 4, 6, 39};
  const std::vector<RoomObject> supports = room_.objects;
  for (const RoomObject& o : supports) {
    if (std::find(std::begin(kSupports), std::end(kSupports), o.nyu40_id) == std::end(kSupports))
      continue;
    const double top = o.center.z() + o.half_extents.z();
    if (top > 1.6 || o.half_extents.x() < 0.12 || o.half_extents.y() < 0.12) continue;
    std::vector<Volume> on_top;
    for (int k = cad_rng_.integer(0, 3); k > 0; --k) {
      auto [item, ok] = pick(small);
      if (!ok) continue;
      const Eigen::Vector3d sz = item.bounds().sizes();
      const double yaw = o.yaw + cad_rng_.uniform(-std::numbers::pi, std::numbers::pi);
      const double r = 0.5 * std::hypot(sz.x(), sz.y());  // any yaw fits within this
      if (r >= std::min(o.half_extents.x(), o.half_extents.y())) continue;
      const double lx = cad_rng_.uniform(-o.half_extents.x() + r, o.half_extents.x() - r),
                   ly = cad_rng_.uniform(-o.half_extents.y() + r, o.half_extents.y() - r);
      const double c = std::cos(o.yaw), sn = std::sin(o.yaw);
      const Volume v{{o.center.x() + c * lx - sn * ly, o.center.y() + sn * lx + c * ly},
                     {r, r},
                     0,
                     top,
                     top + sz.z()};
      if (v.z1 > room_.ceiling_height - 0.02) continue;
      bool clear = true;
      for (const Volume& u : on_top) clear = clear && !overlap(v, u, 0.01);
      if (!clear) continue;
      on_top.push_back(v);
      commit({{item, 0, 0, 0, top}}, v.center.x(), v.center.y(), yaw);
    }
  }
  // On the floor: plants, bins, bags, floor lamps.
  if (floor_items.empty()) return;
  for (int k = cad_rng_.integer(1, 2 + int(area_ / 10)); k > 0; --k) {
    auto [item, ok] = pick(floor_items);
    if (ok && !place_against_wall({{item, 0, 0, 0, 0}}, 10, false, 0.05, 0.02))
      place_free({{item, 0, 0, 0, 0}}, 10, 0.3);
  }
}

// ---- furnishing ----------------------------------------------------------------------------

Group RoomBuilder::desk_with_chair() {
  DeskSize ds;
  Group g{{desk(rng_, ds), 0, 0, 0, 0}};
  Design c = chair(rng_, false);
  const Eigen::Vector3d cs = c.bounds().sizes();
  // Tucked into the knee space if it fits there (turned a little), else pulled out.
  const double slack = ds.knee_width - cs.y() - 0.04;
  const double tuck = slack > 0 ? rng_.uniform(0.08, 0.16) : -0.03;
  const double turn = slack > 0 ? rng_.uniform(-1, 1) * std::min(0.15, 0.4 * slack / cs.x())
                                : rng_.uniform(-0.3, 0.3);
  const double y = ds.knee_y + (slack > 0 ? rng_.uniform(-0.25, 0.25) * slack : 0);
  g.push_back({c, ds.depth / 2 + cs.x() / 2 - tuck, y, std::numbers::pi + turn, 0});
  return g;
}

Group RoomBuilder::table_with_chairs(double length, double width, bool round) {
  Group g{
      {round ? round_table(rng_, length / 2) : table(rng_, length, width, rng_.uniform(0.72, 0.76)),
       0, 0, 0, 0}};
  Rng chair_rng(rng_.next());  // the chairs at one table match
  const Design c = chair(chair_rng, false);
  const Eigen::Vector3d cs = c.bounds().sizes();
  // Chairs tuck in between the legs when there is room there, else stand pulled out.
  auto add_chair = [&](double x, double y, double yaw, double max_tuck) {
    const Eigen::Vector2d out(std::cos(yaw + std::numbers::pi),
                              std::sin(yaw + std::numbers::pi));  // from the table to the chair
    const double tuck = std::min(max_tuck, rng_.uniform(0.08, 0.18));
    g.push_back({c, x + out.x() * (cs.x() / 2 - tuck), y + out.y() * (cs.x() / 2 - tuck),
                 yaw + rng_.uniform(-0.05, 0.05), 0});
  };
  if (round) {
    const int n = rng_.integer(3, 4);
    for (int i = 0; i < n; ++i) {
      const double a = 2 * std::numbers::pi * i / n;
      // The chair's legs stay clear of the pedestal's foot (radius 0.25).
      add_chair(std::cos(a) * length / 2, std::sin(a) * length / 2, a + std::numbers::pi,
                std::max(-0.03, length / 2 - 0.29));
    }
    return g;
  }
  const double between_legs = length - 0.24, pitch = cs.y() + 0.1;
  const int per_side = std::max(1, int(between_legs / pitch));
  const double max_tuck = per_side * pitch <= between_legs ? 1.0 : -0.03;
  for (int side : {-1, 1})
    for (int i = 0; i < per_side; ++i) {
      if (rng_.chance(0.2)) continue;  // an empty place
      add_chair(-between_legs / 2 + between_legs * (i + 0.5) / per_side, side * width / 2,
                side > 0 ? -std::numbers::pi / 2 : std::numbers::pi / 2, max_tuck);
    }
  if (length > 1.5 && rng_.chance(0.5))
    add_chair(length / 2, 0, std::numbers::pi, width - 0.24 >= pitch ? 1.0 : -0.03);
  return g;
}

void RoomBuilder::add_clutter(int n) {
  for (int i = 0; i < n; ++i) {
    const Group g{{otherfurniture(rng_), 0, 0, 0, 0}};
    if (!place_against_wall(g, 10, false, 0.05, 0.02)) place_free(g, 20, 0.4);
  }
}

void RoomBuilder::add_pictures(int n) {
  for (int i = 0; i < n; ++i) {
    Design p = picture(rng_);
    const double h = p.bounds().sizes().z();
    place_against_wall({{p, 0, 0, 0, rng_.uniform(1.5, 1.75) - h / 2}}, 20, false, 0.05, 0.0);
  }
}

void RoomBuilder::furnish_bathroom() {
  double len = 0, depth = 0;
  Design tub = bathtub(rng_, len, depth);
  place_against_wall({{tub, 0, 0, 0, 0}, {shower_curtain(rng_, len), depth / 2 + 0.02, 0, 0, 0}},
                     30, true);
  place_against_wall(with_clearance(toilet(rng_), 0.6), 30);
  place_against_wall(with_clearance(pedestal_sink(rng_), 0.5), 30);
  if (rng_.chance(0.6))
    place_against_wall(
        {{cabinet(rng_, rng_.uniform(0.4, 0.8), 0.4, rng_.uniform(0.6, 0.9)), 0, 0, 0, 0}}, 20);
  add_clutter(rng_.integer(0, 2));
}

void RoomBuilder::furnish_bedroom() {
  double bw = 0;
  Design b = bed(rng_, bw);
  Group g{{b, 0, 0, 0, 0}};
  const int stands = rng_.integer(0, 2);
  for (int i = 0; i < stands; ++i) {
    Design ns = nightstand(rng_);
    const double s = ns.bounds().sizes().y();
    g.push_back({ns, -b.bounds().sizes().x() / 2 + ns.bounds().sizes().x() / 2,
                 (i ? 1 : -1) * (bw / 2 + 0.05 + s / 2), 0, 0});
  }
  if (!place_against_wall(g, 40)) place_against_wall({g[0]}, 40);
  place_against_wall(
      {{cabinet(rng_, rng_.uniform(0.8, 1.6), 0.6, rng_.uniform(1.8, 2.1)), 0, 0, 0, 0}}, 30);
  if (rng_.chance(0.6)) place_against_wall(desk_with_chair(), 30);
  if (rng_.chance(0.5))
    place_against_wall({{bookshelf(rng_, room_.ceiling_height - 0.1), 0, 0, 0, 0}}, 20);
  if (rng_.chance(0.3)) place_against_wall({{chair(rng_), 0, 0, 0, 0}}, 20);
  add_clutter(by_area(rng_.integer(1, 2), 12));
  add_pictures(rng_.integer(1, 3));
}

void RoomBuilder::furnish_kitchen() {
  // A run of base cabinets under a counter top, a sink in it, wall cabinets above; shorter
  // runs, then none above, until one fits.
  const double unit_w = rng_.uniform(0.5, 0.7), depth = 0.6, top = rng_.uniform(0.88, 0.92);
  bool wall_units = rng_.chance(0.6);
  for (int units = rng_.integer(3, 5); units >= 1; --units) {
    const double len = units * unit_w;
    Group run;
    for (int i = 0; i < units; ++i)
      run.push_back({cabinet(rng_, unit_w - 0.005, depth - 0.02, top - 0.04), -0.01,
                     -len / 2 + unit_w * (i + 0.5), 0, 0});
    run.push_back({counter_top(rng_, len, depth, top), 0, 0, 0, 0});
    run.push_back(
        {kitchen_sink(rng_, top), 0, -len / 2 + unit_w * (rng_.integer(0, units - 1) + 0.5), 0, 0});
    if (wall_units)
      for (int i = 0; i < units; ++i)
        run.push_back({cabinet(rng_, unit_w - 0.01, 0.35, 0.7), -depth / 2 + 0.175,
                       -len / 2 + unit_w * (i + 0.5), 0, 1.45});
    run.push_back({keep_clear(0.7, len, 0, 1.2, depth / 2 + 0.35), 0, 0, 0, 0});
    if (place_against_wall(run, 40, true)) break;
    wall_units = false;
  }
  place_against_wall(with_clearance(refrigerator(rng_), 0.6), 40, true);
  const bool round = rng_.chance(0.3);
  for (double scale : {1.0, 0.8, 0.65}) {
    const double len = scale * (round ? rng_.uniform(0.9, 1.2) : rng_.uniform(1.1, 1.6));
    if (place_free(table_with_chairs(len, std::max(0.6, scale * rng_.uniform(0.7, 0.9)), round), 40,
                   0.45))
      break;
  }
  add_clutter(rng_.integer(0, 2));
}

void RoomBuilder::furnish_living_room() {
  double sd = 0;
  Design s = sofa(rng_, sd);
  const double sw = s.bounds().sizes().y();
  Group g{{s, 0, 0, 0, 0}};
  Design ct =
      table(rng_, std::min(1.2, sw * 0.6), rng_.uniform(0.5, 0.65), rng_.uniform(0.4, 0.46));
  g.push_back({ct, sd / 2 + 0.4 + ct.bounds().sizes().y() / 2, 0, std::numbers::pi / 2, 0});
  if (!place_against_wall(g, 40)) place_against_wall({g[0]}, 40);
  const int armchairs = rng_.integer(0, 2);
  for (int i = by_area(armchairs, 25); i > 0; --i) place_free({{chair(rng_), 0, 0, 0, 0}}, 30, 0.4);
  for (int i = rng_.integer(1, 2); i > 0; --i)
    place_against_wall({{bookshelf(rng_, room_.ceiling_height - 0.1), 0, 0, 0, 0}}, 20);
  place_against_wall(
      {{cabinet(rng_, rng_.uniform(1.0, 1.8), 0.45, rng_.uniform(0.45, 0.6)), 0, 0, 0, 0}}, 20);
  if (rng_.chance(area_ > 25 ? 0.9 : 0.4))
    place_free(table_with_chairs(rng_.uniform(1.0, 1.8), rng_.uniform(0.75, 0.95), false), 60,
               0.45);
  add_clutter(by_area(rng_.integer(1, 3), 15));
  add_pictures(rng_.integer(2, 4));
}

void RoomBuilder::furnish_office() {
  for (int i = by_area(rng_.integer(2, 3), 12); i > 0; --i)
    place_against_wall(desk_with_chair(), 30);
  // Back-to-back desk pairs in the middle of big offices.
  for (int i = by_area(0, 22); i > 0; --i) {
    Group pair = desk_with_chair(), other = desk_with_chair();
    const double d0 = pair[0].design.bounds().sizes().x(),
                 d1 = other[0].design.bounds().sizes().x();
    for (Member m : other) {
      m.x = -m.x - (d0 + d1) / 2 - 0.02;
      m.y = -m.y;
      m.yaw += std::numbers::pi;
      pair.push_back(m);
    }
    place_free(pair, 40, 0.5);
  }
  for (int i = rng_.integer(1, 3); i > 0; --i)
    place_against_wall({{bookshelf(rng_, room_.ceiling_height - 0.1), 0, 0, 0, 0}}, 20);
  for (int i = rng_.integer(1, 3); i > 0; --i)
    place_against_wall(
        {{cabinet(rng_, rng_.uniform(0.4, 1.0), 0.5, rng_.uniform(0.7, 1.3)), 0, 0, 0, 0}}, 20);
  if (rng_.chance(0.7))
    place_free(table_with_chairs(rng_.uniform(1.4, 2.4), rng_.uniform(0.8, 1.0), false), 60, 0.45);
  add_clutter(by_area(rng_.integer(1, 2), 12));
  add_pictures(rng_.integer(1, 3));
}

void RoomBuilder::furnish() {
  // A closed closet / side door on some wall.
  if ((room_.kind == "bedroom" || room_.kind == "office") && rng_.chance(0.5)) {
    const double w = rng_.uniform(0.7, 0.9);
    place_against_wall(
        {{door_leaf(rng_, w, 2.0), 0, 0, 0, 0}, {keep_clear(0.8, w, 0, 2.0, 0.42), 0, 0, 0, 0}}, 30,
        false, 0.03, 0.0);
  }
  if (catalogue_ && room_.kind == "living room" && area_ > 25 && cad_rng_.chance(0.35)) {
    room_.kind = "studio";  // a kitchen run, a bed and a sofa in one room, as in a studio flat
    furnish_kitchen();
    furnish_bedroom();
    furnish_living_room();
    return;
  }
  if (room_.kind == "bathroom") furnish_bathroom();
  else if (room_.kind == "bedroom") furnish_bedroom();
  else if (room_.kind == "kitchen") furnish_kitchen();
  else if (room_.kind == "living room") furnish_living_room();
  else furnish_office();
}

Room RoomBuilder::build() {
  make_shell();
  furnish();
  if (catalogue_) {
    add_catalogue_clutter();
    // The colour camera's white balance under the room's light.
    std::array<float, 3> gain;
    for (float& g : gain) g = float(cad_rng_.uniform(0.88, 1.12));
    const float mean = (gain[0] + gain[1] + gain[2]) / 3;
    for (float& g : gain) g /= mean;
    room_.white_balance = gain;
  }
  return std::move(room_);
}

}  // namespace room_builder

Room generate_room(uint64_t seed, Furniture furniture) {
  return room_builder::RoomBuilder(seed, furniture).build();
}

}  // namespace hida::sim
