// `hida bench guide`: the paper's two user tasks on 100 layouts each with ground-truth
// segmentation, and the cost of information extraction and per-pose updates.
//
// Task 1 (find the passable direction): the wearer stands in a doorway of a wide, open corridor;
// obstacles of assorted kinds close every direction within 3 m except one gap (0.9-1.3 m wide)
// in a random direction ahead. Pass: the first suggested sector is the gap's sector.
// Task 2 (find a chair): a simulated room (hida::sim), a random start and heading. Pass: the
// reported direction is within one sector and the distance within 0.2 m of the ground-truth box
// of the chair found; every ground-truth object in the body-wide corridor must be named.
#include <numbers>
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <random>

#include "guidance/geometry.hpp"
#include "guidance/synthetic.hpp"
#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/core/instance.hpp"
#include "hida/core/labels.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/wording/wording.hpp"
#include "hida/sim/sim.hpp"

namespace {

using namespace hida;
using namespace hida::guidance;
using namespace hida::wording;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// CPU time of this thread: on a machine shared with builds, wall time mostly measures the queue.
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int sector_distance(int a, int b) {
  const int d = std::abs(a - b) % kSectors;
  return std::min(d, kSectors - d);
}

// ---- Task 1 ----

struct Task1Layout {
  PointCloud cloud;
  double gap_lo = 0, gap_hi = 0;  // bearings of the gap's edges (wearer at the origin, yaw 0)
};

// Bearing interval a box covers, seen from the origin (boxes stay in front: no wrap).
std::pair<double, double> bearing_extent(const synthetic::Box& b) {
  double lo = 1e9, hi = -1e9;
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) {
      const double c = std::cos(b.yaw), s = std::sin(b.yaw);
      const Eigen::Vector2d corner =
          b.center + Eigen::Vector2d(c * sx * b.half.x() - s * sy * b.half.y(),
                                     s * sx * b.half.x() + c * sy * b.half.y());
      const double a = std::atan2(corner.y(), corner.x());
      lo = std::min(lo, a), hi = std::max(hi, a);
    }
  return {lo, hi};
}

Task1Layout make_task1(uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  Task1Layout L;
  // The wearer at (0, 0) looks into the corridor (+x); the wall with the door is 0.3 m behind.
  constexpr double kWallX = -0.3, kDoorHalf = 0.45;
  synthetic::add_floor(L.cloud, {kWallX, -6}, {6, 6}, 0.04);
  int id = 1;
  for (int side : {-1, 1}) {
    synthetic::Box wall;
    wall.center = {kWallX - 0.06, side * (kDoorHalf + 2.8)};
    wall.half = {0.06, 2.8};
    wall.z1 = 2.6;
    wall.nyu40 = 1;
    synthetic::add_box(L.cloud, wall, 0.03);
  }
  // Kinds: chair, table, cabinet, bookshelf, and an unrecognised box (no benchmark class).
  struct Kind {
    int32_t nyu40;
    double half_w, half_d, height;
  };
  const Kind kinds[] = {{5, 0.24, 0.24, 0.9},
                        {7, 0.6, 0.4, 0.75},
                        {3, 0.45, 0.25, 1.1},
                        {10, 0.45, 0.2, 1.8},
                        {29, 0.3, 0.3, 0.5}};
  auto place = [&](double bearing, double radius, const Kind& k, double yaw_jitter) {
    synthetic::Box b;
    b.center = radius * Eigen::Vector2d(std::cos(bearing), std::sin(bearing));
    b.half = {k.half_d, k.half_w};  // wide side towards the wearer
    b.yaw = bearing + yaw_jitter;
    b.z1 = k.height;
    b.nyu40 = k.nyu40;
    return b;
  };
  const double gap_centre = uni(-70, 70) * kDeg;
  const double gap_width = uni(0.9, 1.3);
  const double flank_radius = uni(1.3, 2.2);
  // The flanks' nearest corners are up to 0.4 m closer than their centres: size the gap there.
  const double half_angle = std::asin(gap_width / 2 / (flank_radius - 0.4));
  L.gap_lo = gap_centre - half_angle, L.gap_hi = gap_centre + half_angle;
  // From each edge of the gap outwards to the wall, each obstacle's near edge (towards the gap)
  // 3 degrees inside the previous one's far edge, so no straight walk slips between them.
  std::vector<synthetic::Box> boxes;
  for (int side : {-1, 1}) {
    double edge = side < 0 ? L.gap_lo : L.gap_hi;
    bool flank = true;
    while (side < 0 ? edge > -95 * kDeg : edge < 95 * kDeg) {
      const Kind& k = kinds[std::uniform_int_distribution<int>(0, 4)(rng)];
      const double radius = flank ? flank_radius : uni(1.0, 2.5);
      const double jitter = flank ? 0 : uni(-0.3, 0.3);
      double centre = edge + side * std::atan2(k.half_w, radius);
      synthetic::Box b;
      double far = 0;
      for (int it = 0; it < 20; ++it) {  // fixed point: move until the near edge sits at `edge`
        b = place(centre, radius, k, jitter);
        const auto [lo, hi] = bearing_extent(b);
        centre += edge - (side < 0 ? hi : lo);
        far = side < 0 ? lo : hi;
      }
      b.instance_id = id++;
      boxes.push_back(b);
      edge = far - side * 3 * kDeg;
      flank = false;
    }
  }
  // Clutter beyond the 3 m range, which must not matter.
  for (int i = 0; i < 4; ++i) {
    const Kind& k = kinds[std::uniform_int_distribution<int>(0, 4)(rng)];
    boxes.push_back(place(uni(-80, 80) * kDeg, uni(3.8, 5.5), k, uni(-1, 1)));
    boxes.back().instance_id = id++;
  }
  for (const synthetic::Box& b : boxes) synthetic::add_box(L.cloud, b, 0.02);
  return L;
}

// ---- Task 2 ----

struct OrientedRect {
  Eigen::Vector2d center, half;
  double yaw;
};

// Separating axis test for two oriented rectangles.
bool overlaps(const OrientedRect& a, const OrientedRect& b) {
  auto axes = [](const OrientedRect& r) {
    return std::array<Eigen::Vector2d, 2>{Eigen::Vector2d(std::cos(r.yaw), std::sin(r.yaw)),
                                          Eigen::Vector2d(-std::sin(r.yaw), std::cos(r.yaw))};
  };
  const auto aa = axes(a), ba = axes(b);
  const Eigen::Vector2d d = b.center - a.center;
  for (const auto& ax : {aa[0], aa[1], ba[0], ba[1]}) {
    const double ra = a.half.x() * std::abs(aa[0].dot(ax)) + a.half.y() * std::abs(aa[1].dot(ax));
    const double rb = b.half.x() * std::abs(ba[0].dot(ax)) + b.half.y() * std::abs(ba[1].dot(ax));
    if (std::abs(d.dot(ax)) > ra + rb) return false;
  }
  return true;
}

bool is_stuff(const sim::RoomObject& o) {
  return o.nyu40_id == sim::kNyuFloor || o.nyu40_id == sim::kNyuCeiling;
}

struct Task2Result {
  bool has_chair = false, found = false, direction_ok = false, distance_ok = false;
  int corridor_truth = 0, corridor_named = 0, named_extra = 0;
  double distance_error = 0;
  std::string missed;  // ground-truth corridor objects not named
};

Task2Result run_task2(uint64_t seed, const Settings& config, const std::string& png_dir,
                      double* build_s) {
  Task2Result r;
  const sim::Room room = sim::generate_room(seed);
  const int chair_class = *class_from_name("chair");
  if (std::none_of(room.objects.begin(), room.objects.end(), [&](const sim::RoomObject& o) {
        return class_from_nyu40(o.nyu40_id) == chair_class;
      }))
    return r;
  r.has_chair = true;
  const PointCloud cloud = room.surface_samples(0.02);
  const auto t0 = Clock::now();
  const SceneModel scene =
      build_scene(cloud, instances_from_labels(cloud), Eigen::Vector3d::Zero(), config);
  *build_s += seconds_since(t0);

  // A start inside the room, clear of every object by half a body plus a margin.
  std::mt19937_64 rng(seed * 7919 + 1);
  const Eigen::AlignedBox3d bounds = room.bounds();
  WearerPose pose;
  for (int attempt = 0;; ++attempt) {
    auto uni = [&](double a, double b) {
      return std::uniform_real_distribution<double>(a, b)(rng);
    };
    const Eigen::Vector2d p(uni(bounds.min().x(), bounds.max().x()),
                            uni(bounds.min().y(), bounds.max().y()));
    bool ok = room.contains_xy(p);
    for (const sim::RoomObject& o : room.objects)
      if (ok && !is_stuff(o) && o.nyu40_id != sim::kNyuWall)
        ok = synthetic::distance_to_footprint(synthetic::box_of(o), p) > 0.4;
    // Away from the walls too: probe the footprint polygon around the start.
    for (int k = 0; ok && k < 8; ++k)
      ok = room.contains_xy(p + 0.4 * Eigen::Vector2d(std::cos(k * std::numbers::pi / 4),
                                                      std::sin(k * std::numbers::pi / 4)));
    if (ok || attempt > 10000) {
      pose = {p.x(), p.y(), uni(-std::numbers::pi, std::numbers::pi)};
      break;
    }
  }
  const FindReport rep = find_object(scene, pose, "find a chair");
  if (rep.object < 0) return r;
  r.found = true;
  const sim::RoomObject* target = room.object(scene.objects[rep.object].instance_id);
  if (!target) return r;
  const WearerFrame frame(pose);
  const Eigen::Vector2d truth_floor =
      synthetic::nearest_on_footprint(synthetic::box_of(*target), {pose.x, pose.y});
  const Eigen::Vector2d truth = frame.to_wearer(truth_floor);
  r.distance_error = std::abs(rep.view.distance_m - truth.norm());
  r.distance_ok = r.distance_error <= 0.2;
  r.direction_ok =
      sector_distance(rep.view.sector, sector_of_bearing(std::atan2(truth.y(), truth.x()))) <= 1;

  // The straight walk the wearer was told about: a body-wide rectangle from the start to the
  // point of the chair that was reported (any point of the chair is a fine goal, and a chair's
  // legs and its box need not agree on which is nearest). Which ground-truth objects stand in it?
  const Eigen::Vector2d start(pose.x, pose.y);
  const Eigen::Vector2d along = frame.to_floor(rep.view.nearest) - start;
  const OrientedRect corridor{start + along / 2,
                              {along.norm() / 2, config.body_width_m / 2},
                              std::atan2(along.y(), along.x())};
  for (const sim::RoomObject& o : room.objects) {
    if (o.instance_id == target->instance_id || is_stuff(o)) continue;
    const double z0 = o.center.z() - o.half_extents.z(), z1 = o.center.z() + o.half_extents.z();
    if (z1 < config.ankle_height_m || z0 > config.head_height_m) continue;
    const synthetic::Box b = synthetic::box_of(o);
    if (!overlaps(corridor, {b.center, b.half, b.yaw})) continue;
    ++r.corridor_truth;
    // Recognised objects are matched by instance (any of those merged into one obstacle);
    // unclaimed geometry by a blob whose nearest point is on the object, or one of the same kind
    // (walls meeting at a corner are one blob).
    const bool named =
        std::any_of(rep.on_the_way.begin(), rep.on_the_way.end(), [&](const Obstacle& ob) {
          if (ob.object >= 0)
            return std::any_of(ob.objects.begin(), ob.objects.end(), [&](int k) {
              return scene.objects[k].instance_id == o.instance_id;
            });
          return synthetic::distance_to_footprint(b, frame.to_floor(ob.nearest)) < 0.1 ||
                 ob.class_index == class_from_nyu40(o.nyu40_id);
        });
    r.corridor_named += named;
    if (!named) r.missed += o.class_name + " " + std::to_string(o.instance_id) + " ";
  }
  r.named_extra = std::max(0, static_cast<int>(rep.on_the_way.size()) - r.corridor_named);
  const bool pass = r.direction_ok && r.distance_ok && r.corridor_named == r.corridor_truth;
  if (!png_dir.empty() && !pass)
    write_top_view(png_dir + "/task2-seed" + std::to_string(seed) + ".png", scene, pose, nullptr,
                   &rep);
  return r;
}

// The paper's extraction for one pose: a full pass over the points per query, per instance the
// nearest point and the four extreme points in the wearer's frame.
double paper_extraction(const PointCloud& cloud, const std::vector<int32_t>& owner, int instances,
                        const WearerPose& pose) {
  const WearerFrame frame(pose);
  std::vector<double> nearest(instances, 1e30);
  std::vector<Eigen::Vector4d> ext(instances, Eigen::Vector4d(1e30, -1e30, 1e30, -1e30));
  for (size_t i = 0; i < cloud.size(); ++i) {
    const int k = owner[i];
    if (k < 0) continue;
    const Eigen::Vector2d q = frame.to_wearer(cloud.xyz[i].head<2>().cast<double>());
    nearest[k] = std::min(nearest[k], q.squaredNorm());
    ext[k] = Eigen::Vector4d(std::min(ext[k][0], q.x()), std::max(ext[k][1], q.x()),
                             std::min(ext[k][2], q.y()), std::max(ext[k][3], q.y()));
  }
  double sink = 0;
  for (int k = 0; k < instances; ++k) sink += nearest[k] + ext[k].sum();
  return sink;
}

int run(int argc, char** argv) {
  CLI::App app{"Guidance: the paper's two user tasks, extraction time and pose-update rate"};
  int layouts = 100;
  uint64_t seed = 1;
  app.add_option("--layouts", layouts, "layouts per task")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "first seed");
  std::string png_dir;
  app.add_option("--png-dir", png_dir,
                 "write top views of the layouts that fail here (an existing folder)");
  HIDA_CLI_PARSE(app, argc, argv);
  Settings config;
  int max_brief_words = 0;
  auto check_brief = [&](const std::vector<Sentence>& said) {
    Speech s(Verbosity::brief);
    max_brief_words = std::max(max_brief_words, count_words(s.say(said)));
    while (s.has_more()) max_brief_words = std::max(max_brief_words, count_words(s.more()));
  };

  // Task 1.
  int t1_sector = 0, t1_in_gap = 0;
  for (int i = 0; i < layouts; ++i) {
    const Task1Layout L = make_task1(seed + i);
    const SceneModel scene =
        build_scene(L.cloud, instances_from_labels(L.cloud), Eigen::Vector3d::Zero(), config);
    const ObstacleReport rep = avoid_obstacles(scene, {0, 0, 0}, 3.0);
    check_brief(describe(scene, rep, {Directions::clock}));
    const int truth = sector_of_bearing((L.gap_lo + L.gap_hi) / 2);
    if (!rep.free.empty()) {
      t1_sector += rep.free[0].sector == truth;
      t1_in_gap += rep.free[0].bearing_rad > L.gap_lo && rep.free[0].bearing_rad < L.gap_hi;
    }
    if ((rep.free.empty() || rep.free[0].sector != truth) && !png_dir.empty())
      write_top_view(png_dir + "/task1-layout" + std::to_string(i) + ".png", scene, {0, 0, 0}, &rep,
                     nullptr);
    if (rep.free.empty() || rep.free[0].sector != truth)
      std::printf("task1 layout %d: gap %.0f..%.0f deg (sector %d), first %s\n", i, L.gap_lo / kDeg,
                  L.gap_hi / kDeg, truth,
                  rep.free.empty() ? "none"
                                   : strprintf("%.0f deg (sector %d)",
                                               rep.free[0].bearing_rad / kDeg, rep.free[0].sector)
                                         .c_str());
  }
  std::printf(
      "task 1: gap sector first in %d / %d layouts; first direction inside the gap in %d / %d\n",
      t1_sector, layouts, t1_in_gap, layouts);

  // Task 2.
  int t2_rooms = 0, t2_ok = 0, t2_found = 0, corridor_truth = 0, corridor_named = 0, extra = 0,
      all_named = 0;
  double build_s = 0, worst_error = 0;
  for (uint64_t s = seed; t2_rooms < layouts && s < seed + 20 * static_cast<uint64_t>(layouts);
       ++s) {
    const Task2Result r = run_task2(s, config, png_dir, &build_s);
    if (!r.has_chair) continue;
    ++t2_rooms;
    t2_found += r.found;
    t2_ok += r.direction_ok && r.distance_ok;
    worst_error = std::max(worst_error, r.distance_error);
    corridor_truth += r.corridor_truth;
    corridor_named += r.corridor_named;
    all_named += r.corridor_named == r.corridor_truth;
    extra += r.named_extra;
    if (!(r.direction_ok && r.distance_ok) || r.corridor_named != r.corridor_truth)
      std::printf(
          "task2 room seed %llu: found %d direction %d distance error %.2f m, corridor %d / %d named%s%s\n",
          static_cast<unsigned long long>(s), r.found, r.direction_ok, r.distance_error,
          r.corridor_named, r.corridor_truth,
          r.missed.empty() ? "" : ", missed: ", r.missed.c_str());
  }
  std::printf(
      "task 2: %d rooms with a chair, found %d, direction and distance right in %d (worst distance error "
      "%.2f m); corridor objects named %d / %d (all named in %d rooms), %d extra named\n",
      t2_rooms, t2_found, t2_ok, worst_error, corridor_named, corridor_truth, all_named, extra);

  // Extraction on 200k points of a furnished simulated room (the first from `seed` with at least
  // 12 objects), against the paper's way: a pass over the points for every pose.
  sim::Room room;
  for (uint64_t s = seed;; ++s) {
    room = sim::generate_room(s);
    if (std::count_if(room.objects.begin(), room.objects.end(), [](const sim::RoomObject& o) {
          return is_instance_class(class_from_nyu40(o.nyu40_id));
        }) >= 12)
      break;
  }
  const PointCloud dense = room.surface_samples(0.01);
  PointCloud cloud;
  const size_t want = 200000, step = std::max<size_t>(1, dense.size() / want);
  for (size_t i = 0; i < dense.size() && cloud.size() < want; i += step)
    cloud.push_back_from(dense, i);
  const std::vector<Instance> instances = instances_from_labels(cloud);
  std::vector<double> build_times, build_cpu;
  SceneModel scene;
  for (int rep = 0; rep < 21; ++rep) {
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_s();
    scene = build_scene(cloud, instances, Eigen::Vector3d::Zero(), config);
    build_cpu.push_back(thread_cpu_s() - c0);
    build_times.push_back(seconds_since(t0));
  }
  std::sort(build_times.begin(), build_times.end());
  std::sort(build_cpu.begin(), build_cpu.end());
  const double build_ms = build_cpu[10] * 1e3;
  std::vector<int32_t> owner(cloud.size(), -1);
  for (size_t k = 0; k < instances.size(); ++k)
    for (uint32_t i : instances[k].points) owner[i] = static_cast<int32_t>(k);

  const Eigen::Vector3d c = room.bounds().center();
  auto pose_at = [&](int i) {
    return WearerPose{c.x() + 0.3 * std::cos(i * 0.1), c.y() + 0.3 * std::sin(i * 0.1), i * 0.05};
  };
  constexpr int kPoses = 200;
  double sink = 0;
  auto t0 = Clock::now();
  for (int i = 0; i < kPoses; ++i) sink += view_objects(scene, pose_at(i)).size();
  const double views_s = seconds_since(t0) / kPoses;
  t0 = Clock::now();
  for (int i = 0; i < kPoses; ++i)
    sink += paper_extraction(cloud, owner, static_cast<int>(instances.size()), pose_at(i));
  const double paper_s = seconds_since(t0) / kPoses;
  t0 = Clock::now();
  for (int i = 0; i < kPoses; ++i) {
    const WearerPose p = pose_at(i);
    sink += view_objects(scene, p).size() + avoid_obstacles(scene, p, config.range_m).free.size();
  }
  const double pose_s = seconds_since(t0) / kPoses;
  t0 = Clock::now();
  constexpr int kFinds = 20;
  for (int i = 0; i < kFinds; ++i) sink += find_object(scene, pose_at(i), "chair").walking_m;
  const double find_s = seconds_since(t0) / kFinds;
  std::printf(
      "extraction (%s, %zu points, %zu instances, grid %dx%d), 21 runs: CPU %.2f ms median; wall %.2f ms "
      "median, %.2f ms best\n",
      room.kind.c_str(), cloud.size(), instances.size(), scene.grid.width, scene.grid.height,
      build_ms, build_times[10] * 1e3, build_times[0] * 1e3);
  std::printf(
      "per pose: five points of every object %.3f ms, the paper's pass over the points %.3f ms (%.0fx); "
      "with obstacle avoidance %.3f ms (%.0f Hz); find a chair %.2f ms%s\n",
      views_s * 1e3, paper_s * 1e3, paper_s / views_s, pose_s * 1e3, 1 / pose_s, find_s * 1e3,
      sink == 0 ? " (nothing computed?)" : "");

  hida::cli::print_goal("task1_gap_sector_first", 100.0 * t1_sector / layouts, "%", ">=", 95);
  hida::cli::print_goal("task2_direction_and_distance", t2_rooms ? 100.0 * t2_ok / t2_rooms : 0,
                        "%", ">=", 95);
  hida::cli::print_goal("task2_corridor_objects_named",
                        corridor_truth ? 100.0 * corridor_named / corridor_truth : 100, "%",
                        ">=", 100);
  hida::cli::print_goal("extraction_200k_points", build_ms, "ms", "<=", 5);
  hida::cli::print_goal("pose_update_rate", 1 / pose_s, "Hz", ">=", 100);
  hida::cli::print_goal("brief_words", max_brief_words, "words",
                        "<=", word_budget(Verbosity::brief));
  return 0;
}

}  // namespace

// A namespace-scope const has internal linkage: the extern declaration exports it.
extern const hida::cli::Command hida_bench_guide;
const hida::cli::Command hida_bench_guide = {
    "guide", "guidance: the paper's two tasks, extraction time", &run};
