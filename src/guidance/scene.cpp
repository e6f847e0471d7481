// The top-view scene model: one pass over the cloud fills the occupancy grid and every
// instance's footprint; per-pose views re-express the footprints in the wearer's frame.
#include <algorithm>
#include <cmath>
#include <limits>

#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "hida/guidance/guidance.hpp"
#include "guidance/geometry.hpp"

namespace hida::guidance {

namespace {
// A stray point kilometres away must not make a gigabyte grid: the model covers at most this
// far from the scan origin (the L515 sees 9 m).
constexpr double kMaxReachM = 20.0;
constexpr double kMarginM = 0.5;  // free border so paths can pass the outermost objects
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

SceneModel build_scene(const PointCloud& cloud, const std::vector<Instance>& instances,
                       const Eigen::Vector3d& scan_origin, const Config::Guidance& config) {
  cloud.validate();
  const size_t n = cloud.size();
  SceneModel scene;
  scene.scan_origin = scan_origin;
  scene.config = config;

  // Which instance claims each point (the instance lists are authoritative, not the cloud's
  // per-point ids, so perception's output and ground truth go through the same path).
  std::vector<int32_t> owner(n, -1);
  for (size_t k = 0; k < instances.size(); ++k)
    for (uint32_t i : instances[k].points) {
      if (i >= n) fail("guidance: instance %zu names point %u of a %zu-point cloud", k, i, n);
      owner[i] = static_cast<int32_t>(k);
    }

  // Grid bounds: the cloud's extent, clipped to kMaxReachM around the scan origin.
  Eigen::Vector2d lo(scan_origin.x(), scan_origin.y()), hi = lo;
  const Eigen::Vector2d reach_lo = lo.array() - kMaxReachM, reach_hi = lo.array() + kMaxReachM;
  for (const Eigen::Vector3f& p : cloud.xyz) {
    if (!p.allFinite()) continue;
    const Eigen::Vector2d q = p.head<2>().cast<double>().cwiseMax(reach_lo).cwiseMin(reach_hi);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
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
    scene.objects[k].instance_id = static_cast<int>(k) + 1;
    scene.objects[k].min_z = std::numeric_limits<float>::max();
    scene.objects[k].max_z = std::numeric_limits<float>::lowest();
    if (cloud.has_labels() && !instances[k].points.empty())
      scene.objects[k].instance_id = cloud.instance[instances[k].points.front()];
  }
  // Last instance that touched each cell: drops the repeats of spatially ordered points cheaply;
  // the few left when instances interleave in a cell are removed by the sort below.
  std::vector<int32_t> last_owner(cells, -1);

  const float ankle = static_cast<float>(config.ankle_height_m);
  const float head = static_cast<float>(config.head_height_m);
  const bool labelled = !cloud.semantic.empty();
  const double inv = 1.0 / kCellM;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if (!p.allFinite()) continue;
    const int cx = static_cast<int>(std::floor((p.x() - grid.origin.x()) * inv));
    const int cy = static_cast<int>(std::floor((p.y() - grid.origin.y()) * inv));
    if (!grid.contains(cx, cy)) continue;
    const int32_t c = grid.index(cx, cy);
    const int32_t k = owner[i];
    if (p.z() <= head) {
      // Ceilings are not floor: only what lies below head height says "the scan looked here".
      grid.flags[c] |= OccupancyGrid::kObserved;
      if (p.z() >= ankle) {
        grid.flags[c] |= OccupancyGrid::kOccupied;
        if (k < 0) {
          grid.flags[c] |= OccupancyGrid::kUnclaimed;
          if (labelled) grid.label[c] = static_cast<int8_t>(class_from_nyu40(cloud.semantic[i]));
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

  for (size_t k = 0; k < instances.size(); ++k) {
    SceneObject& o = scene.objects[k];
    std::vector<int32_t>& fc = footprint_cells[k];
    std::sort(fc.begin(), fc.end());
    fc.erase(std::unique(fc.begin(), fc.end()), fc.end());
    o.footprint.reserve(fc.size());
    for (int32_t c : fc)
      o.footprint.push_back(grid.center_of(c % grid.width, c / grid.width).cast<float>());
    if (count[k] > 0) {
      o.centroid = (centroid_sum[k].head<2>() / static_cast<double>(count[k])).cast<float>();
    } else {
      o.min_z = o.max_z = 0;
    }
  }
  return scene;
}

ObjectView view_object(const SceneModel& scene, const WearerPose& pose, int object) {
  const SceneObject& o = scene.objects.at(object);
  const WearerFrame frame(pose);
  ObjectView v;
  v.object = object;
  if (o.footprint.empty()) return v;
  double best = std::numeric_limits<double>::max();
  Eigen::Vector2d lo(best, best), hi(-best, -best);
  for (const Eigen::Vector2f& f : o.footprint) {
    const Eigen::Vector2d q = frame.to_wearer(f.cast<double>());
    const double d = q.squaredNorm();
    if (d < best) best = d, v.nearest = q;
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
  // Angular extent about the nearest point's bearing (footprints seen from outside span less
  // than a half turn, so offsets from that bearing never wrap).
  double left = 0, right = 0;
  for (const Eigen::Vector2f& f : o.footprint) {
    const Eigen::Vector2d q = frame.to_wearer(f.cast<double>());
    const double off = wrap_angle(std::atan2(q.y(), q.x()) - centre);
    left = std::max(left, off);
    right = std::min(right, off);
  }
  v.span_first = sector_of_bearing(centre + left);
  v.span_last = sector_of_bearing(centre + right);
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
