// The top-view scene model: one pass over the cloud fills the occupancy grid and every
// instance's footprint; per-pose views re-express the footprints in the wearer's frame.
#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "hida/guidance/guidance.hpp"
#include "guidance/geometry.hpp"

namespace hida::guidance {

namespace {

constexpr int kFloorClass = 1;  // kClasses[1]
// A stray point kilometres away must not make a gigabyte grid: the model covers at most this
// far from the scan origin (the L515 sees 9 m).
constexpr double kMaxReachM = 20.0;
constexpr double kMarginM = 0.5;  // free border so paths can pass the outermost objects
// Andrew's monotone chain; `pts` are distinct.
std::vector<Eigen::Vector2f> convex_hull(std::vector<Eigen::Vector2f> pts) {
  if (pts.size() < 3) return pts;
  std::sort(pts.begin(), pts.end(), [](const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  auto cross = [](const Eigen::Vector2f& o, const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2f> hull(2 * pts.size());
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {  // lower chain
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, lower = k + 1; i-- > 0;) {  // upper chain
    while (k >= lower && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  hull.resize(k - 1);
  return hull;
}

// Objects whose footprints come within kTouchCells of each other are one physical thing: the
// network cuts a desk from its pedestal, a door into fragments, and the wearer walks into both.
constexpr int kTouchCells = 2;

int find_root(std::vector<int>& parent, int k) {
  while (parent[k] != k) k = parent[k] = parent[parent[k]];
  return k;
}

// Labels every object with its group (the smallest index in it). Each cell remembers the last
// object stamped on it; an object that touches a cell joins whoever stamped it, and that one
// joined every earlier object there, so touching is caught through the chain.
void group_touching(SceneModel& scene, const std::vector<std::vector<int32_t>>& cells_of) {
  const OccupancyGrid& g = scene.grid;
  const int n = static_cast<int>(scene.objects.size());
  std::vector<int> parent(n);
  for (int k = 0; k < n; ++k) parent[k] = k;
  std::vector<int32_t> stamp(g.flags.size(), -1);
  for (int k = 0; k < n; ++k) {
    for (int32_t c : cells_of[k]) {
      const int x = c % g.width, y = c / g.width;
      for (int dy = -kTouchCells; dy <= kTouchCells; ++dy)
        for (int dx = -kTouchCells; dx <= kTouchCells; ++dx) {
          if (!g.contains(x + dx, y + dy)) continue;
          const int32_t other = stamp[g.index(x + dx, y + dy)];
          if (other >= 0 && other != k) parent[find_root(parent, k)] = find_root(parent, other);
        }
    }
    for (int32_t c : cells_of[k]) stamp[c] = k;
  }
  std::vector<int> smallest(n, n);
  for (int k = 0; k < n; ++k)
    smallest[find_root(parent, k)] = std::min(smallest[find_root(parent, k)], k);
  for (int k = 0; k < n; ++k) scene.objects[k].group = smallest[find_root(parent, k)];
}

}  // namespace

WearerPose wearer_pose_from_camera(const Eigen::Isometry3d& floor_from_camera) {
  const Eigen::Vector3d forward = floor_from_camera.linear().col(2);  // optical +z
  const Eigen::Vector3d t = floor_from_camera.translation();
  return {t.x(), t.y(), std::atan2(forward.y(), forward.x())};
}

int sector_of_bearing(double bearing_rad) {
  const double clockwise = -bearing_rad;  // clock angle grows clockwise, bearing to the left
  int s = static_cast<int>(std::floor(clockwise / kSectorRad + 0.5)) % kSectors;
  return s < 0 ? s + kSectors : s;
}

double bearing_of_sector(int sector) { return wrap_angle(-sector * kSectorRad); }

const char* region_words(int sector) {
  constexpr const char* kRegions[] = {"ahead", "on your right", "behind you", "on your left"};
  return kRegions[((sector + 1) % kSectors) / 3];
}

Eigen::Vector2i OccupancyGrid::cell_of(const Eigen::Vector2d& p) const {
  return {static_cast<int>(std::floor((p.x() - origin.x()) / kCellM)),
          static_cast<int>(std::floor((p.y() - origin.y()) / kCellM))};
}

Eigen::Vector2d OccupancyGrid::center_of(int cx, int cy) const {
  return origin + Eigen::Vector2d((cx + 0.5) * kCellM, (cy + 0.5) * kCellM);
}

uint8_t OccupancyGrid::at(const Eigen::Vector2d& p) const {
  const Eigen::Vector2i c = cell_of(p);
  return contains(c.x(), c.y()) ? flags[index(c.x(), c.y())] : 0;
}

settings::Section settings_section(Settings& s) {
  using namespace settings;
  const ClassScores scores{size_t(kNumClasses)};
  return {"guidance",
          {{"range_m", s.range_m, kObstacleRangeM},
           {"body_width_m", s.body_width_m, RealRange{0.2, 2}},
           {"ankle_height_m", s.ankle_height_m, RealRange{0, 1}},
           {"head_height_m", s.head_height_m, RealRange{0.5, 3}},
           {"wording", s.wording, Choices{{"clock", "relative"}}},
           {"verbosity", s.verbosity, Choices{{"brief", "normal", "detailed"}}},
           {"units", s.units, Choices{{"metres", "feet", "steps"}}},
           {"step_length_m", s.step_length_m, RealRange{0.3, 1.5}},
           {"certain_thresholds", s.certain_thresholds, scores},
           {"maybe_thresholds", s.maybe_thresholds, scores}}};
}

SceneModel build_scene(const PointCloud& cloud, const std::vector<Instance>& instances,
                       const Eigen::Vector3d& scan_origin, const Settings& config) {
  return build_scene(cloud, instances, scan_origin, config, config_confidence(config));
}

SceneModel build_scene(const PointCloud& cloud, const std::vector<Instance>& instances,
                       const Eigen::Vector3d& scan_origin, const Settings& config,
                       const Confidence& confidence) {
  cloud.validate();
  const size_t n = cloud.size();
  SceneModel scene;
  scene.scan_origin = scan_origin;
  scene.config = config;
  scene.confidence = confidence;

  // Which instance claims each point (the instance lists are authoritative, not the cloud's
  // per-point ids, so perception's output and ground truth go through the same path).
  std::vector<int32_t> owner(n, -1);
  for (size_t k = 0; k < instances.size(); ++k)
    for (uint32_t i : instances[k].points) {
      if (i >= n) fail("guidance: instance %zu names point %u of a %zu-point cloud", k, i, n);
      owner[i] = static_cast<int32_t>(k);
    }

  // Grid bounds: the cloud's extent, clipped to kMaxReachM around the scan origin. (Plain
  // float min/max with no branch but the finiteness test, so the loop vectorises.)
  float lox = static_cast<float>(scan_origin.x()), hix = lox;
  float loy = static_cast<float>(scan_origin.y()), hiy = loy;
  for (const Eigen::Vector3f& p : cloud.xyz) {
    const bool finite =
        std::abs(p.x()) < 1e30f && std::abs(p.y()) < 1e30f && std::abs(p.z()) < 1e30f;
    lox = std::min(lox, finite ? p.x() : lox);
    hix = std::max(hix, finite ? p.x() : hix);
    loy = std::min(loy, finite ? p.y() : loy);
    hiy = std::max(hiy, finite ? p.y() : hiy);
  }
  const Eigen::Vector2d origin_xy(scan_origin.x(), scan_origin.y());
  const Eigen::Vector2d lo =
      Eigen::Vector2d(lox, loy).cwiseMax((origin_xy.array() - kMaxReachM).matrix());
  const Eigen::Vector2d hi =
      Eigen::Vector2d(hix, hiy).cwiseMin((origin_xy.array() + kMaxReachM).matrix());
  OccupancyGrid& grid = scene.grid;
  grid.origin = lo.array() - kMarginM;
  grid.width = static_cast<int>(std::ceil((hi.x() - lo.x() + 2 * kMarginM) / kCellM)) + 1;
  grid.height = static_cast<int>(std::ceil((hi.y() - lo.y() + 2 * kMarginM) / kCellM)) + 1;
  const size_t cells = static_cast<size_t>(grid.width) * grid.height;
  grid.flags.assign(cells, 0);
  grid.label.assign(cells, -1);

  scene.objects.resize(instances.size());
  std::vector<std::vector<int32_t>> footprint_cells(instances.size());
  std::vector<Eigen::Vector3d> centroid_sum(instances.size(), Eigen::Vector3d::Zero());
  std::vector<size_t> count(instances.size(), 0);
  for (size_t k = 0; k < instances.size(); ++k) {
    scene.objects[k].class_index = instances[k].class_index;
    scene.objects[k].score = instances[k].score;
    scene.objects[k].certainty = confidence.of(instances[k].class_index, instances[k].score);
    scene.objects[k].instance_id = static_cast<int>(k) + 1;
    scene.objects[k].min_z = std::numeric_limits<float>::max();
    scene.objects[k].max_z = std::numeric_limits<float>::lowest();
    if (cloud.has_labels() && !instances[k].points.empty())
      scene.objects[k].instance_id = cloud.instance[instances[k].points.front()];
  }
  // Last instance that touched each cell: drops the repeats of spatially ordered points cheaply;
  // the few left when instances interleave in a cell are removed below.
  std::vector<int32_t> last_owner(cells, -1);

  const float ankle = static_cast<float>(config.ankle_height_m);
  const float head = static_cast<float>(config.head_height_m);
  const bool labelled = !cloud.semantic.empty();
  const float inv = static_cast<float>(1.0 / kCellM);
  const float ox = static_cast<float>(grid.origin.x()), oy = static_cast<float>(grid.origin.y());
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    // Cell coordinates; NaN fails both tests, points beyond the reach fall outside.
    const float fx = (p.x() - ox) * inv, fy = (p.y() - oy) * inv;
    if (!(fx >= 0 && fy >= 0 && fx < grid.width && fy < grid.height) || !std::isfinite(p.z()))
      continue;
    const int cx = static_cast<int>(fx), cy = static_cast<int>(fy);
    const int32_t c = grid.index(cx, cy);
    const int32_t k = owner[i];
    if (p.z() <= head) {
      // Ceilings are not floor: only what lies below head height says "the scan looked here".
      grid.flags[c] |= OccupancyGrid::kObserved;
      if (p.z() >= ankle) {
        grid.flags[c] |= OccupancyGrid::kOccupied;
        if (k < 0) {
          grid.flags[c] |= OccupancyGrid::kUnclaimed;
          // Floor above the ankle is a mislabel, not a name to speak ("Floor, 0.6 metres"): such
          // a cell stays an unnamed obstacle.
          const int cls = labelled ? class_from_nyu40(cloud.semantic[i]) : -1;
          if (labelled) grid.label[c] = static_cast<int8_t>(cls == kFloorClass ? -1 : cls);
        }
      }
    }
    if (k < 0) continue;
    SceneObject& o = scene.objects[k];
    o.min_z = std::min(o.min_z, p.z());
    o.max_z = std::max(o.max_z, p.z());
    o.in_band |= p.z() >= ankle && p.z() <= head;
    centroid_sum[k] += p.cast<double>();
    ++count[k];
    if (last_owner[c] != k) {
      last_owner[c] = k;
      footprint_cells[k].push_back(c);
    }
  }

  // Instance by instance, the stamp now removes every repeat exactly (no sort needed).
  std::fill(last_owner.begin(), last_owner.end(), -1);
  for (size_t k = 0; k < instances.size(); ++k) {
    SceneObject& o = scene.objects[k];
    std::erase_if(footprint_cells[k], [&](int32_t c) {
      if (last_owner[c] == static_cast<int32_t>(k)) return true;
      last_owner[c] = static_cast<int32_t>(k);
      return false;
    });
    o.footprint.reserve(footprint_cells[k].size());
    for (int32_t c : footprint_cells[k])
      o.footprint.push_back(grid.center_of(c % grid.width, c / grid.width).cast<float>());
    o.hull = convex_hull(o.footprint);
    if (count[k] > 0) {
      o.centroid = (centroid_sum[k].head<2>() / static_cast<double>(count[k])).cast<float>();
    } else {
      o.min_z = o.max_z = 0;
    }
  }
  group_touching(scene, footprint_cells);
  return scene;
}

ObjectView view_object(const SceneModel& scene, const WearerPose& pose, int object) {
  const SceneObject& o = scene.objects.at(object);
  const WearerFrame frame(pose);
  ObjectView v;
  v.object = object;
  if (o.footprint.empty()) return v;
  // The nearest point needs every cell (footprints are not convex); extremes and the angular
  // span only the hull's vertices.
  double best = std::numeric_limits<double>::max();
  for (const Eigen::Vector2f& f : o.footprint) {
    const Eigen::Vector2d q = frame.to_wearer(f.cast<double>());
    const double d = q.squaredNorm();
    if (d < best) best = d, v.nearest = q;
  }
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  for (const Eigen::Vector2f& f : o.hull) {
    const Eigen::Vector2d q = frame.to_wearer(f.cast<double>());
    if (q.x() < lo.x()) lo.x() = q.x(), v.extremes[0] = q;
    if (q.x() > hi.x()) hi.x() = q.x(), v.extremes[1] = q;
    if (q.y() < lo.y()) lo.y() = q.y(), v.extremes[2] = q;
    if (q.y() > hi.y()) hi.y() = q.y(), v.extremes[3] = q;
  }
  v.distance_m = std::sqrt(best);
  const double centre = std::atan2(v.nearest.y(), v.nearest.x());
  v.sector = sector_of_bearing(centre);
  if (v.distance_m < kCellM) {  // standing in it: it is all around
    v.span_first = 0, v.span_last = kSectors - 1;
    return v;
  }
  // Seen from outside its hull, the hull's vertices hold an object's angular extremes; from
  // inside it (the crook of an L-shaped sofa) every cell must be asked.
  const Eigen::Vector2f at(static_cast<float>(pose.x), static_cast<float>(pose.y));
  bool inside_hull = o.hull.size() >= 3;
  for (size_t i = 0; inside_hull && i < o.hull.size(); ++i) {
    const Eigen::Vector2f a = o.hull[i], b = o.hull[(i + 1) % o.hull.size()];
    inside_hull = (b.x() - a.x()) * (at.y() - a.y()) - (b.y() - a.y()) * (at.x() - a.x()) >= 0;
  }
  std::tie(v.span_first, v.span_last) =
      sector_span(inside_hull ? o.footprint : o.hull,
                  [&](const Eigen::Vector2f& f) { return frame.to_wearer(f.cast<double>()); });
  return v;
}

std::vector<ObjectView> view_objects(const SceneModel& scene, const WearerPose& pose) {
  std::vector<ObjectView> views;
  views.reserve(scene.objects.size());
  for (size_t k = 0; k < scene.objects.size(); ++k)
    views.push_back(view_object(scene, pose, static_cast<int>(k)));
  return views;
}

}  // namespace hida::guidance
