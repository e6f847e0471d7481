// Per-pose questions on the scene model: which way is free, which directions were never
// scanned, and the way to the nearest object of a class.
#include <numbers>
#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <tuple>

#include "hida/core/labels.hpp"
#include "hida/guidance/guidance.hpp"
#include "guidance/geometry.hpp"

namespace hida::guidance {

namespace {

constexpr int kBins = 360;  // 1-degree bearings for the passability profile
constexpr double kBinRad = 2 * std::numbers::pi / kBins;
constexpr int kRaysPerSector = 10;       // scan-coverage rays
constexpr double kNearBlindM = 0.5;      // a belt camera never sees the floor at its feet
constexpr double kCoverageReachM = 3.0;  // how far out "unscanned" is judged (at least)
constexpr double kGapMarginRad =
    5 * std::numbers::pi / 180;  // keep off a gap's edges by up to this
constexpr int kMinGapBins = 3;   // narrower free slivers are discretisation noise
constexpr int kBridge = 2;       // cells: gaps this small do not split an obstacle
constexpr int kWallClass = 0;    // kClasses[0]

int bin_of(double bearing) {
  const int b = static_cast<int>(std::floor((wrap_angle(bearing) + std::numbers::pi) / kBinRad));
  return std::clamp(b, 0, kBins - 1);
}
double bearing_of_bin(int b) { return (b + 0.5) * kBinRad - std::numbers::pi; }

// Body half-width plus half a cell: cells are tested by their centres.
double clearance_m(const SceneModel& scene) { return scene.config.body_width_m / 2 + kCellM / 2; }

// Inclusive cell window around a floor point.
struct Window {
  int x0, y0, x1, y1;
};
Window window_around(const OccupancyGrid& g, const Eigen::Vector2d& lo_xy,
                     const Eigen::Vector2d& hi_xy) {
  const Eigen::Vector2i lo = g.cell_of(lo_xy), hi = g.cell_of(hi_xy);
  return {std::max(lo.x(), 0), std::max(lo.y(), 0), std::min(hi.x(), g.width - 1),
          std::min(hi.y(), g.height - 1)};
}

// Did the scan look along this bearing? March out from the blind zone: an occupied cell means
// the scan saw something there; otherwise at least 30 % of the cells passed must be observed.
bool ray_seen(const OccupancyGrid& g, const WearerFrame& frame, double bearing, double reach) {
  const Eigen::Vector2d dir(std::cos(bearing), std::sin(bearing));
  int steps = 0, seen = 0;
  for (double r = kNearBlindM; r <= reach; r += kCellM) {
    const uint8_t f = g.at(frame.to_floor(r * dir));
    if (f & OccupancyGrid::kOccupied) return true;
    seen += (f & OccupancyGrid::kObserved) != 0;
    ++steps;
  }
  return steps > 0 && seen * 10 >= steps * 3;
}

std::array<bool, kSectors> unscanned_sectors(const SceneModel& scene, const WearerPose& pose,
                                             double reach) {
  const WearerFrame frame(pose);
  std::array<bool, kSectors> unscanned{};
  for (int s = 0; s < kSectors; ++s) {
    int seen = 0;
    for (int r = 0; r < kRaysPerSector; ++r) {
      const double off = ((r + 0.5) / kRaysPerSector - 0.5) * kSectorRad;
      seen += ray_seen(scene.grid, frame, bearing_of_sector(s) + off, reach);
    }
    unscanned[s] = seen * 2 < kRaysPerSector;
  }
  return unscanned;
}

// Nearest point, sector and clockwise span of a set of wearer-frame points.
Obstacle obstacle_from_points(const std::vector<Eigen::Vector2d>& pts, int object,
                              int class_index) {
  Obstacle o;
  o.object = object;
  o.class_index = class_index;
  double best = std::numeric_limits<double>::max();
  for (const auto& q : pts)
    if (q.squaredNorm() < best) best = q.squaredNorm(), o.nearest = q;
  o.distance_m = std::sqrt(best);
  o.sector = sector_of_bearing(std::atan2(o.nearest.y(), o.nearest.x()));
  std::tie(o.span_first, o.span_last) =
      sector_span(pts, [](const Eigen::Vector2d& q) { return q; });
  return o;
}

// Names an obstacle of recognised objects (nearest first) by its nearest certain one, else its
// nearest maybe one; an obstacle of unnamed objects only is "obstacle", from geometry alone.
void name_obstacle(const SceneModel& scene, Obstacle& o) {
  for (Certainty level : {Certainty::certain, Certainty::maybe})
    for (int k : o.objects)
      if (scene.objects[k].certainty == level) {
        o.class_index = scene.objects[k].class_index;
        o.certainty = level;
        return;
      }
  o.class_index = -1;
  o.certainty = Certainty::unnamed;
}

Obstacle obstacle_from_view(const SceneModel& scene, const ObjectView& v) {
  Obstacle o;
  o.object = v.object;
  o.objects = {v.object};
  name_obstacle(scene, o);
  o.distance_m = v.distance_m;
  o.sector = v.sector;
  o.span_first = v.span_first;
  o.span_last = v.span_last;
  o.nearest = v.nearest;
  return o;
}

// Occupied cells no instance claimed (walls, unrecognised things) inside `w` that pass
// `keep(floor_xy)`, grouped into blobs, each named by its most common label. Cells up to
// kBridge apart join one blob: the two faces of a thin wall are one obstacle to walk into.
template <typename Keep>
std::vector<Obstacle> unclaimed_blobs(const SceneModel& scene, const WearerPose& pose, Window w,
                                      Keep keep) {
  const OccupancyGrid& g = scene.grid;
  const WearerFrame frame(pose);
  std::vector<Obstacle> blobs;
  if (w.x0 > w.x1 || w.y0 > w.y1) return blobs;
  const int ww = w.x1 - w.x0 + 1, wh = w.y1 - w.y0 + 1;
  constexpr uint8_t kRaw = OccupancyGrid::kOccupied | OccupancyGrid::kUnclaimed;
  // 0 = not a candidate, 1 = candidate, 2 = taken
  std::vector<uint8_t> state(static_cast<size_t>(ww) * wh, 0);
  for (int y = w.y0; y <= w.y1; ++y)
    for (int x = w.x0; x <= w.x1; ++x)
      if ((g.flags[g.index(x, y)] & kRaw) == kRaw && keep(g.center_of(x, y)))
        state[(y - w.y0) * ww + (x - w.x0)] = 1;
  std::vector<int> stack;
  std::vector<Eigen::Vector2d> pts;
  for (int start = 0; start < ww * wh; ++start) {
    if (state[start] != 1) continue;
    pts.clear();
    std::array<int, kNumClasses + 1> votes{};
    stack.assign(1, start);
    state[start] = 2;
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      const int x = c % ww + w.x0, y = c / ww + w.y0;
      pts.push_back(frame.to_wearer(g.center_of(x, y)));
      ++votes[g.label[g.index(x, y)] + 1];
      for (int dy = -kBridge; dy <= kBridge; ++dy)
        for (int dx = -kBridge; dx <= kBridge; ++dx) {
          const int nx = x + dx - w.x0, ny = y + dy - w.y0;
          if (nx < 0 || ny < 0 || nx >= ww || ny >= wh) continue;
          const int nc = ny * ww + nx;
          if (state[nc] == 1) state[nc] = 2, stack.push_back(nc);
        }
    }
    // Only walls keep their name: any other class would be said from the semantic head alone,
    // with no instance score to say how sure it is.
    const int label =
        static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin()) - 1;
    blobs.push_back(obstacle_from_points(pts, -1, label == kWallClass ? kWallClass : -1));
    if (label != kWallClass) blobs.back().certainty = Certainty::unnamed;
  }
  return blobs;
}

void sort_nearest_first(std::vector<Obstacle>& obstacles) {
  std::stable_sort(obstacles.begin(), obstacles.end(), [](const Obstacle& a, const Obstacle& b) {
    return a.distance_m < b.distance_m;
  });
}

// One obstacle per physical thing: recognised obstacles of one group (SceneObject::group)
// become one at the nearest one's distance and sector, spanning them all, named anew. Keeps
// the nearest-first order of `obstacles`.
std::vector<Obstacle> merge_physical(const SceneModel& scene, const WearerPose& pose,
                                     std::vector<Obstacle> obstacles) {
  std::vector<Obstacle> out;
  const WearerFrame frame(pose);
  for (Obstacle& o : obstacles) {
    auto same = std::find_if(out.begin(), out.end(), [&](const Obstacle& m) {
      return o.object >= 0 && m.object >= 0 &&
             scene.objects[m.object].group == scene.objects[o.object].group;
    });
    if (same == out.end()) {
      out.push_back(std::move(o));
      continue;
    }
    same->objects.insert(same->objects.end(), o.objects.begin(), o.objects.end());
    std::vector<Eigen::Vector2f> hulls;
    for (int k : same->objects)
      hulls.insert(hulls.end(), scene.objects[k].hull.begin(), scene.objects[k].hull.end());
    std::tie(same->span_first, same->span_last) = sector_span(
        hulls, [&](const Eigen::Vector2f& f) { return frame.to_wearer(f.cast<double>()); });
    name_obstacle(scene, *same);
  }
  return out;
}

// Where to walk inside a free gap [a, a + width] (bearings, unwrapped). The wearer will walk
// the centre of the sector we name, so prefer a sector centre inside the gap (with a margin),
// the one nearest straight ahead; a gap too narrow to hold one is named by its middle.
double pick_in_gap(double a, double width) {
  const double m = std::min(kGapMarginRad, width / 2);
  double best = a + width / 2, best_cost = std::numeric_limits<double>::max();
  for (int s = -2 * kSectors; s <= 2 * kSectors; ++s) {  // sector centres over two turns
    const double c = s * kSectorRad;
    if (c >= a + m && c <= a + width - m && std::abs(wrap_angle(c)) < best_cost)
      best = c, best_cost = std::abs(wrap_angle(c));
  }
  return wrap_angle(best);
}

// Cells that are occupied (1) or within `clearance` of an occupied cell (2), leaving out the
// cells of `exclude` objects (the target of a search may be walked up to).
std::vector<uint8_t> inflated_grid(const SceneModel& scene, const std::vector<int>& exclude,
                                   double clearance) {
  const OccupancyGrid& g = scene.grid;
  std::vector<uint8_t> occupied(g.flags.size(), 0);
  for (size_t c = 0; c < g.flags.size(); ++c)
    occupied[c] = (g.flags[c] & OccupancyGrid::kOccupied) != 0;
  // A cell shared with an excluded object's footprint is that object's, not an obstacle.
  for (int k : exclude)
    for (const Eigen::Vector2f& f : scene.objects[k].footprint) {
      const Eigen::Vector2i c = g.cell_of(f.cast<double>());
      if (g.contains(c.x(), c.y())) occupied[g.index(c.x(), c.y())] = 0;
    }
  const int r = static_cast<int>(std::ceil(clearance / kCellM));
  std::vector<Eigen::Vector2i> disk;
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx)
      if ((dx * dx + dy * dy) * kCellM * kCellM <= clearance * clearance) disk.emplace_back(dx, dy);
  std::vector<uint8_t> out(occupied.size(), 0);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      if (!occupied[g.index(x, y)]) continue;
      // Interior cells of a blob only re-mark what their neighbours mark: skip them.
      if (x > 0 && y > 0 && x + 1 < g.width && y + 1 < g.height && occupied[g.index(x - 1, y)] &&
          occupied[g.index(x + 1, y)] && occupied[g.index(x, y - 1)] &&
          occupied[g.index(x, y + 1)]) {
        out[g.index(x, y)] = 1;
        continue;
      }
      for (const auto& d : disk) {
        const int nx = x + d.x(), ny = y + d.y();
        if (g.contains(nx, ny) && out[g.index(nx, ny)] == 0) out[g.index(nx, ny)] = 2;
      }
      out[g.index(x, y)] = 1;
    }
  return out;
}

// Is the body-wide straight segment a -> b (floor frame) clear on an inflated grid? Samples
// within `skip_m` of `a` are ignored: the wearer may stand close to a wall.
bool segment_clear(const OccupancyGrid& g, const std::vector<uint8_t>& inflated,
                   const Eigen::Vector2d& a, const Eigen::Vector2d& b, double skip_m) {
  const double len = (b - a).norm();
  for (double t = skip_m; t <= len; t += kCellM / 2) {
    const Eigen::Vector2i c = g.cell_of(a + (b - a) * (t / len));
    if (g.contains(c.x(), c.y()) && inflated[g.index(c.x(), c.y())] != 0) return false;
  }
  return true;
}

// Another instance of the same class that touches `target` (the same group) is the same thing
// split by the segmentation -- a chair's seat and its back -- not something standing in the way.
bool fragment_of(const SceneObject& o, const SceneObject& target) {
  return o.class_index == target.class_index && o.group == target.group;
}

// The body-wide corridor of a straight walk a -> b: points ahead of the wearer (not beside or
// behind), up to a cell past b (a table top over the chair it ends at is in the way), within
// `half_width` of the line.
bool in_corridor(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                 double half_width) {
  const Eigen::Vector2d ab = b - a;
  const double len = ab.norm();
  if (len <= 0) return false;
  const Eigen::Vector2d u = ab / len, ap = p - a;
  const double along = ap.dot(u);
  return along > 0 && along <= len + kCellM &&
         std::abs(u.x() * ap.y() - u.y() * ap.x()) <= half_width;
}

}  // namespace

ObstacleReport avoid_obstacles(const SceneModel& scene, const WearerPose& pose, double range_m) {
  ObstacleReport rep;
  rep.pose = pose;
  rep.range_m = range_m;
  const OccupancyGrid& g = scene.grid;
  const WearerFrame frame(pose);
  const double clearance = clearance_m(scene);
  const Eigen::Vector2d at(pose.x, pose.y);
  const Window w = window_around(g, at.array() - range_m, at.array() + range_m);

  // Passability profile: a bearing is blocked when an occupied cell within range lies within
  // half a body width of the walk along it (the cell at distance d blocks asin(c / d) either
  // side of its bearing; one closer than c blocks its whole half-plane).
  std::array<bool, kBins> blocked{};
  for (int y = w.y0; y <= w.y1; ++y)
    for (int x = w.x0; x <= w.x1; ++x) {
      if (!(g.flags[g.index(x, y)] & OccupancyGrid::kOccupied)) continue;
      const Eigen::Vector2d q = frame.to_wearer(g.center_of(x, y));
      const double d = q.norm();
      if (d > range_m || d < 1e-6) continue;
      const double half = d <= clearance ? std::numbers::pi / 2 : std::asin(clearance / d);
      const int b0 = bin_of(std::atan2(q.y(), q.x()) - half);
      const int span = static_cast<int>(std::ceil(2 * half / kBinRad)) + 1;
      for (int i = 0; i < span; ++i) blocked[(b0 + i) % kBins] = true;
    }

  // Coverage along each bearing (free means seen free, not merely not seen). Judged out to at
  // least kCoverageReachM whatever the range: a belt camera sees the floor only from a metre or
  // two out, so a short range alone would find nothing scanned.
  const double reach = std::max(range_m, kCoverageReachM);
  std::array<bool, kBins / 3> seen{};
  for (int r = 0; r < kBins / 3; ++r)
    seen[r] = ray_seen(g, frame, bearing_of_bin(3 * r + 1), reach);
  rep.unscanned = unscanned_sectors(scene, pose, reach);

  std::array<bool, kBins> passable{};
  for (int b = 0; b < kBins; ++b) passable[b] = !blocked[b] && seen[b / 3];
  for (int s = 0; s < kSectors; ++s) {
    bool any = false;
    for (int i = -15; i < 15; ++i)
      any |= !blocked[bin_of(bearing_of_sector(s) + (i + 0.5) * kBinRad)];
    rep.blocked[s] = !any;
  }

  // Free gaps: runs of passable bins around the circle.
  int start = -1;
  for (int b = 0; b < kBins; ++b)
    if (!passable[b]) start = b;
  if (start < 0) {
    rep.free.push_back({0.0, 0, 2 * std::numbers::pi});  // nothing anywhere within range
  } else {
    for (int i = 1; i <= kBins; ++i) {
      const int b = (start + i) % kBins;
      if (!passable[b]) continue;
      int len = 0;
      while (len < kBins && passable[(b + len) % kBins]) ++len;
      if (len >= kMinGapBins) {
        const double a = bearing_of_bin(b) - kBinRad / 2, width = len * kBinRad;
        const double pick = pick_in_gap(a, width);
        rep.free.push_back({pick, sector_of_bearing(pick), width});
      }
      i += len;
    }
    std::sort(rep.free.begin(), rep.free.end(), [](const FreeDirection& a, const FreeDirection& b) {
      return std::abs(a.bearing_rad) < std::abs(b.bearing_rad);
    });
  }
  if (rep.free.empty()) {
    for (int s : {0, 11, 1, 10, 2, 9, 3, 8, 4, 7, 5, 6})  // nearest ahead first
      if (rep.unscanned[s] && !rep.blocked[s]) rep.unscanned_fallback.push_back(s);
  }

  for (const ObjectView& v : view_objects(scene, pose))
    if (scene.objects[v.object].in_band && !scene.objects[v.object].footprint.empty() &&
        v.distance_m <= range_m)
      rep.obstacles.push_back(obstacle_from_view(scene, v));
  sort_nearest_first(rep.obstacles);
  rep.obstacles = merge_physical(scene, pose, std::move(rep.obstacles));
  for (Obstacle& o : unclaimed_blobs(
           scene, pose, w, [&](const Eigen::Vector2d& p) { return (p - at).norm() <= range_m; }))
    rep.obstacles.push_back(o);
  sort_nearest_first(rep.obstacles);
  return rep;
}

namespace {

// Objects of a class named with this certainty (and with a footprint to walk to).
std::vector<int> candidates_of(const SceneModel& scene, int cls, Certainty level) {
  std::vector<int> out;
  for (size_t k = 0; k < scene.objects.size(); ++k)
    if (scene.objects[k].class_index == cls && scene.objects[k].certainty == level &&
        !scene.objects[k].footprint.empty())
      out.push_back(static_cast<int>(k));
  return out;
}

// The nearest of `candidates` by walking distance, and the route to it: Dijkstra from the
// wearer over the grid. Occupied cells are walls; cells within half a body of one are passable
// at a high price (the wearer may start in such a spot, and a slightly narrow passage beats
// none). The candidates' cells are the goals. Walled off: the nearest by straight line, said
// without a route.
void route_to_nearest(const SceneModel& scene, const WearerPose& pose,
                      const std::vector<int>& candidates, FindReport& rep) {
  const OccupancyGrid& g = scene.grid;
  const std::vector<uint8_t> inflated = inflated_grid(scene, candidates, clearance_m(scene));
  std::vector<int> goal_of(g.flags.size(), -1);
  for (int k : candidates)
    for (const Eigen::Vector2f& f : scene.objects[k].footprint) {
      const Eigen::Vector2i c = g.cell_of(f.cast<double>());
      if (g.contains(c.x(), c.y())) goal_of[g.index(c.x(), c.y())] = k;
    }
  const Eigen::Vector2d at(pose.x, pose.y);
  Eigen::Vector2i sc = g.cell_of(at);
  sc = sc.cwiseMax(Eigen::Vector2i::Zero()).cwiseMin(Eigen::Vector2i(g.width - 1, g.height - 1));
  const int start = g.index(sc.x(), sc.y());
  std::vector<float> dist(g.flags.size(), std::numeric_limits<float>::infinity());
  std::vector<int32_t> parent(g.flags.size(), -1);
  using Item = std::pair<float, int32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  dist[start] = 0;
  open.push({0.f, start});
  int goal = -1;
  constexpr float kTightCost = 5.f;
  while (!open.empty()) {
    const auto [d, c] = open.top();
    open.pop();
    if (d > dist[c]) continue;
    if (goal_of[c] >= 0) {
      goal = c;
      break;
    }
    const int x = c % g.width, y = c / g.width;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if ((dx | dy) == 0 || !g.contains(x + dx, y + dy)) continue;
        const int nc = g.index(x + dx, y + dy);
        if (inflated[nc] == 1 && goal_of[nc] < 0) continue;
        const float step = static_cast<float>(kCellM * ((dx && dy) ? std::sqrt(2.0) : 1.0)) *
                           (inflated[nc] == 2 ? kTightCost : 1.f);
        if (d + step < dist[nc]) {
          dist[nc] = d + step;
          parent[nc] = c;
          open.push({d + step, nc});
        }
      }
  }
  if (goal >= 0) {
    rep.object = goal_of[goal];
    for (int c = goal; c >= 0; c = parent[c])
      rep.path.push_back(g.center_of(c % g.width, c / g.width));
    std::reverse(rep.path.begin(), rep.path.end());
    rep.path.front() = at;
    rep.walking_m = 0;
    for (size_t i = 1; i < rep.path.size(); ++i)
      rep.walking_m += (rep.path[i] - rep.path[i - 1]).norm();
    return;
  }
  double best = std::numeric_limits<double>::max();
  for (int k : candidates) {
    const double d = view_object(scene, pose, k).distance_m;
    if (d < best) best = d, rep.object = k;
  }
}

// What stands in the body-wide corridor of the straight line to the found object (the paper's
// "Attention, a chair in this direction"), one per physical thing, nearest first; and where to
// head first when something does.
void plan_walk(const SceneModel& scene, const WearerPose& pose, FindReport& rep) {
  const OccupancyGrid& g = scene.grid;
  const double clearance = clearance_m(scene);
  const Eigen::Vector2d at(pose.x, pose.y);
  rep.view = view_object(scene, pose, rep.object);
  const WearerFrame frame(pose);
  const Eigen::Vector2d target = frame.to_floor(rep.view.nearest);
  rep.first_leg_bearing = std::atan2(rep.view.nearest.y(), rep.view.nearest.x());
  rep.first_leg_m = rep.view.distance_m;

  for (size_t k = 0; k < scene.objects.size(); ++k) {
    const SceneObject& o = scene.objects[k];
    if (static_cast<int>(k) == rep.object || !o.in_band ||
        fragment_of(o, scene.objects[rep.object]))
      continue;
    const bool hit =
        std::any_of(o.footprint.begin(), o.footprint.end(), [&](const Eigen::Vector2f& f) {
          return in_corridor(f.cast<double>(), at, target, clearance);
        });
    if (hit)
      rep.on_the_way.push_back(
          obstacle_from_view(scene, view_object(scene, pose, static_cast<int>(k))));
  }
  sort_nearest_first(rep.on_the_way);
  rep.on_the_way = merge_physical(scene, pose, std::move(rep.on_the_way));
  const Window w = window_around(g, at.cwiseMin(target).array() - clearance,
                                 at.cwiseMax(target).array() + clearance);
  for (Obstacle& o : unclaimed_blobs(scene, pose, w, [&](const Eigen::Vector2d& p) {
         return in_corridor(p, at, target, clearance);
       }))
    rep.on_the_way.push_back(o);
  sort_nearest_first(rep.on_the_way);

  // The straight walk is what we say unless something stands in it; then the route's first leg.
  rep.straight = rep.on_the_way.empty();
  if (!rep.straight && rep.path.size() > 1) {
    // Head for the farthest point of the route that a straight body-wide walk reaches (only the
    // chosen object is not an obstacle now: another chair may be in the way).
    const std::vector<uint8_t> around_target = inflated_grid(scene, {rep.object}, clearance);
    size_t far = 1;
    for (size_t i = rep.path.size() - 1; i > 1; --i)
      if (segment_clear(g, around_target, at, rep.path[i], clearance)) {
        far = i;
        break;
      }
    const Eigen::Vector2d q = frame.to_wearer(rep.path[far]);
    rep.first_leg_bearing = std::atan2(q.y(), q.x());
    rep.first_leg_m = q.norm();
  }
  rep.first_leg_sector = sector_of_bearing(rep.first_leg_bearing);
}

}  // namespace

FindReport find_object(const SceneModel& scene, const WearerPose& pose, std::string_view name) {
  FindReport rep;
  rep.asked = std::string(name);
  rep.asked_class = class_from_spoken(name);
  rep.unscanned = unscanned_sectors(scene, pose, kCoverageReachM);
  if (rep.asked_class < 0) return rep;

  // Tiers, the first with any candidate wins: a certain object of the asked class, a certain
  // one of its stand-in (table <-> desk: the network mixes them up and either holds a cup), then
  // a maybe of the asked class.
  const int table = *class_from_name("table"), desk = *class_from_name("desk");
  struct Tier {
    int cls;
    Certainty level;
  };
  std::vector<Tier> tiers{{rep.asked_class, Certainty::certain}};
  if (rep.asked_class == table || rep.asked_class == desk)
    tiers.push_back({rep.asked_class == table ? desk : table, Certainty::certain});
  tiers.push_back({rep.asked_class, Certainty::maybe});
  for (const Tier& t : tiers) {
    const std::vector<int> candidates = candidates_of(scene, t.cls, t.level);
    if (candidates.empty()) continue;
    rep.found_class = t.cls;
    rep.certainty = t.level;
    route_to_nearest(scene, pose, candidates, rep);
    plan_walk(scene, pose, rep);
    return rep;
  }
  rep.found_class = rep.asked_class;
  return rep;
}

BeaconCue beacon_cue(const SceneModel& scene, const WearerPose& pose, int object) {
  const ObjectView view = view_object(scene, pose, object);
  BeaconCue cue;
  cue.bearing_rad = std::atan2(view.nearest.y(), view.nearest.x());
  cue.distance_m = view.distance_m;
  cue.pan = std::clamp(-cue.bearing_rad / (std::numbers::pi / 2), -1.0, 1.0);
  cue.interval_s = std::clamp(0.05 + 0.2 * cue.distance_m, 0.25, 1.0);
  cue.reached = cue.distance_m <= kBeaconReachedM;
  return cue;
}

}  // namespace hida::guidance
