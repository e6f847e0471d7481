// `hida bench truth`: is what guidance says as certain true? On the shipped model's own
// segmentation of rooms it did not choose its thresholds on (scripts/make_training_data.sh
// rooms, TRACKED=1 for the tracker's maps the daemon segments) and of the real ScanNet scene.
//
// A prediction is real when a ground-truth instance of the same class overlaps it with IoU >=
// 0.25 over the map's vertices (the ScanNet benchmark's counting; models/calibrate.py uses the
// same rule to choose the thresholds). Per room:
//   * certain claims: every object the summary, a find or an obstacle warning would name as
//     certain -- each distinct object once (the summary names every certain object);
//   * "find X" where X is there (a ground-truth instance of X with at least 100 map points) from
//     random standing points: right when the answer is certain, of class X, real, and its
//     distance and sector are within 0.3 m and one sector of that ground-truth object's;
//   * "find X" where X is absent (no ground-truth point of X): right unless it names an X as
//     certain (a "maybe", or "no table, but a desk", says no).
#include <numbers>
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "guidance/geometry.hpp"
#include "hida/core/cli.hpp"
#include "hida/config/config.hpp"
#include "hida/core/files.hpp"
#include "hida/core/error.hpp"
#include "hida/core/instance.hpp"
#include "hida/core/labels.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/nn/nn.hpp"
#include "hida/perception/perception.hpp"

namespace {

using namespace hida;
using namespace hida::guidance;

constexpr double kRightIou = 0.25;
constexpr size_t kPresentPoints = 100;  // perception drops smaller instances: unfindable slivers
constexpr double kDistanceTolM = 0.3;
constexpr double kStandClearM = 0.4;  // a standing point this far from anything occupied

int sector_distance(int a, int b) {
  const int d = std::abs(a - b) % kSectors;
  return std::min(d, kSectors - d);
}

struct Counts {
  int right = 0, total = 0;
  void add(bool ok) { right += ok, ++total; }
  double percent() const { return total ? 100.0 * right / total : 100.0; }
};

// A segmented room with its ground truth, in the floor frame.
struct Room {
  std::string name;
  perception::Segmentation seg;
  SceneModel scene;
  std::vector<Instance> truth;                         // over the map's points
  std::vector<std::vector<Eigen::Vector2d>> truth_xy;  // floor-frame xy of each one's points
  std::vector<int> match;  // per predicted instance: truth index, -1 unreal
};

// The ground-truth instance of the same class that overlaps each prediction most, if by IoU >=
// kRightIou.
std::vector<int> match_predictions(const Room& r, size_t map_points) {
  std::vector<int32_t> owner(map_points, -1);
  for (size_t g = 0; g < r.truth.size(); ++g)
    for (uint32_t i : r.truth[g].points) owner[i] = static_cast<int32_t>(g);
  const std::vector<std::vector<uint32_t>> predicted = perception::instance_vertices(r.seg);
  std::vector<int> match(predicted.size(), -1);
  for (size_t k = 0; k < predicted.size(); ++k) {
    std::map<int, size_t> inter;
    for (uint32_t i : predicted[k])
      if (owner[i] >= 0 && r.truth[owner[i]].class_index == r.seg.instances[k].class_index)
        ++inter[owner[i]];
    double best = kRightIou;
    for (const auto& [g, n] : inter) {
      const double iou = double(n) / double(predicted[k].size() + r.truth[g].points.size() - n);
      if (iou >= best) best = iou, match[k] = g;
    }
  }
  return match;
}

Room load_room(const std::string& cloud_path, const nn::Model& model, const Config& config) {
  Room r;
  r.name = perception::scene_name(cloud_path);
  if (r.name == "scan")
    r.name = std::filesystem::path(cloud_path).parent_path().filename().string();
  const PointCloud map = perception::read_cloud(cloud_path);
  if (!map.has_labels()) fail("%s: no ground-truth labels", cloud_path.c_str());
  r.seg = perception::segment(map, &model, config.perception);
  const Confidence confidence =
      resolve_confidence(config.guidance, model.certain_thresholds(), model.maybe_thresholds());
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // the grid is bounded around the scan's origin
  for (const Eigen::Vector3f& p : r.seg.cloud.xyz)
    centre += p.cast<double>() / double(r.seg.cloud.size());
  r.scene = build_scene(r.seg.cloud, r.seg.instances, centre, config.guidance, confidence);
  r.truth = instances_from_labels(map);
  for (const Instance& t : r.truth) {
    std::vector<Eigen::Vector2d> xy;
    for (uint32_t i : t.points)
      xy.push_back((r.seg.floor_from_map * map.xyz[i].cast<double>()).head<2>());
    r.truth_xy.push_back(std::move(xy));
  }
  r.match = match_predictions(r, map.size());
  return r;
}

// Random standing points on observed free floor, clear of anything occupied.
std::vector<WearerPose> standing_points(const SceneModel& scene, int want, uint64_t seed) {
  const OccupancyGrid& g = scene.grid;
  const int r = static_cast<int>(std::ceil(kStandClearM / kCellM));
  std::mt19937_64 rng(seed);
  std::vector<WearerPose> out;
  for (int attempt = 0; attempt < 20000 && static_cast<int>(out.size()) < want; ++attempt) {
    const int x = std::uniform_int_distribution<int>(r, std::max(r, g.width - 1 - r))(rng);
    const int y = std::uniform_int_distribution<int>(r, std::max(r, g.height - 1 - r))(rng);
    if (!g.contains(x, y) || !(g.flags[g.index(x, y)] & OccupancyGrid::kObserved)) continue;
    bool clear = true;
    for (int dy = -r; clear && dy <= r; ++dy)
      for (int dx = -r; clear && dx <= r; ++dx)
        clear = !g.contains(x + dx, y + dy) ||
                !(g.flags[g.index(x + dx, y + dy)] & OccupancyGrid::kOccupied);
    if (!clear) continue;
    const Eigen::Vector2d p = g.center_of(x, y);
    out.push_back(
        {p.x(), p.y(),
         std::uniform_real_distribution<double>(-std::numbers::pi, std::numbers::pi)(rng)});
  }
  return out;
}

struct Tally {
  Counts certain, certain_said, present, present_or_maybe, absent;
  std::map<std::string, Counts> certain_by_class, present_by_class, absent_by_class;
};

// Every object named as certain by the summary, the finds and the obstacle warnings from these
// poses: once per object for `certain`, once per time said for `certain_said`.
void count_claims(const Room& r, const std::vector<WearerPose>& poses, Tally& t) {
  std::vector<bool> named(r.scene.objects.size(), false);
  auto claim = [&](int k) {
    if (k < 0 || r.scene.objects[k].certainty != Certainty::certain) return;
    t.certain_said.add(r.match[k] >= 0);
    named[k] = true;
  };
  for (size_t k = 0; k < r.scene.objects.size(); ++k)
    if (!r.scene.objects[k].footprint.empty()) claim(static_cast<int>(k));  // the summary
  for (const WearerPose& pose : poses) {
    for (int c = 2; c < kNumClasses; ++c) {
      const FindReport f = find_object(r.scene, pose, kClasses[c].name);
      if (f.certainty == Certainty::certain) claim(f.object);
      for (const Obstacle& o : f.on_the_way)
        for (int k : o.objects) claim(k);
    }
    for (const Obstacle& o : avoid_obstacles(r.scene, pose, r.scene.config.range_m).obstacles)
      for (int k : o.objects) claim(k);
  }
  for (size_t k = 0; k < named.size(); ++k)
    if (named[k]) {
      t.certain.add(r.match[k] >= 0);
      t.certain_by_class[std::string(kClasses[r.scene.objects[k].class_index].name)].add(
          r.match[k] >= 0);
    }
}

// The find answer against the ground truth: of the asked class (certain, or also a maybe),
// real, and where it is.
bool found_right(const Room& r, const WearerPose& pose, const FindReport& f, int cls,
                 Certainty at_least) {
  if (f.object < 0 || f.certainty < at_least || f.found_class != cls || r.match[f.object] < 0)
    return false;
  const WearerFrame frame(pose);
  Eigen::Vector2d nearest(1e9, 1e9);
  for (const Eigen::Vector2d& p : r.truth_xy[r.match[f.object]]) {
    const Eigen::Vector2d q = frame.to_wearer(p);
    if (q.squaredNorm() < nearest.squaredNorm()) nearest = q;
  }
  return std::abs(f.view.distance_m - nearest.norm()) <= kDistanceTolM &&
         sector_distance(f.view.sector, sector_of_bearing(std::atan2(nearest.y(), nearest.x()))) <=
             1;
}

void count_finds(const Room& r, const std::vector<WearerPose>& poses, Tally& t) {
  std::vector<size_t> largest(kNumClasses, 0);
  for (const Instance& g : r.truth)
    largest[g.class_index] = std::max(largest[g.class_index], g.points.size());
  for (int c = 2; c < kNumClasses; ++c) {
    const bool present = largest[c] >= kPresentPoints, absent = largest[c] == 0;
    if (!present && !absent) continue;
    const std::string name(kClasses[c].name);
    for (const WearerPose& pose : poses) {
      const FindReport f = find_object(r.scene, pose, name);
      if (present) {
        const bool ok = found_right(r, pose, f, c, Certainty::certain);
        t.present.add(ok);
        t.present_or_maybe.add(found_right(r, pose, f, c, Certainty::maybe));
        t.present_by_class[name].add(ok);
      } else {
        const bool no = !(f.object >= 0 && f.certainty == Certainty::certain && f.found_class == c);
        t.absent.add(no);
        t.absent_by_class[name].add(no);
      }
    }
  }
}

void print_by_class(const char* what, const std::map<std::string, Counts>& by) {
  std::printf("%s:", what);
  for (const auto& [name, c] : by) std::printf(" %s %d/%d", name.c_str(), c.right, c.total);
  std::printf("\n");
}

int run(int argc, char** argv) {
  CLI::App app{"Guidance: are the objects it names as certain real, and does find answer right?"};
  std::string rooms_dir, scannet = HIDA_SHARED_DIR "/data/scannet_scene0000/scene0000_00", weights,
                         config_path;
  int poses_per_room = 4;
  uint64_t seed = 1;
  app.add_option("--rooms", rooms_dir, "held-out rooms: a folder of room*/scan.ply (labelled maps)")
      ->required();
  app.add_option("--scannet", scannet, "real labelled scan (\"\" to skip)");
  app.add_option("--model", weights, "weights (default: perception.model of the config)");
  app.add_option("--config", config_path, "hida.yaml (default: built-in defaults)");
  app.add_option("--poses", poses_per_room, "standing points per room")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "of the standing points");
  HIDA_CLI_PARSE(app, argc, argv);
  const Config config = config_path.empty() ? Config{} : load_config(config_path);
  if (weights.empty()) weights = resolve_data_path(config.perception.model);
  const nn::Model model = nn::Model::load(weights, config.perception.threads);
  std::printf(
      "model %s; thresholds from %s\n", weights.c_str(),
      resolve_confidence(config.guidance, model.certain_thresholds(), model.maybe_thresholds())
          .source.c_str());

  std::vector<std::string> clouds;
  for (const auto& e : std::filesystem::directory_iterator(rooms_dir))
    if (std::filesystem::exists(e.path() / "scan.ply"))
      clouds.push_back((e.path() / "scan.ply").string());
  std::sort(clouds.begin(), clouds.end());
  if (clouds.empty()) fail("%s: no room*/scan.ply", rooms_dir.c_str());
  Tally sim;
  for (size_t i = 0; i < clouds.size(); ++i) {
    const Room r = load_room(clouds[i], model, config);
    const std::vector<WearerPose> poses = standing_points(r.scene, poses_per_room, seed + i);
    const Tally before = sim;
    count_claims(r, poses, sim);
    count_finds(r, poses, sim);
    std::printf("%s: %zu instances, certain %d/%d real, find present %d/%d, absent %d/%d say no\n",
                r.name.c_str(), r.seg.instances.size(), sim.certain.right - before.certain.right,
                sim.certain.total - before.certain.total, sim.present.right - before.present.right,
                sim.present.total - before.present.total, sim.absent.right - before.absent.right,
                sim.absent.total - before.absent.total);
  }
  std::printf("held out from the threshold choice: %zu rooms in %s\n", clouds.size(),
              rooms_dir.c_str());
  print_by_class("certain real by class", sim.certain_by_class);
  print_by_class("find present right by class", sim.present_by_class);
  print_by_class("find absent says no by class", sim.absent_by_class);
  std::printf("certain claims as said (each time named): %d/%d real\n", sim.certain_said.right,
              sim.certain_said.total);
  std::printf("certain claims (each object once): %d/%d real\n", sim.certain.right,
              sim.certain.total);
  std::printf("find present: right and certain %d/%d; right, certain or maybe %d/%d\n",
              sim.present.right, sim.present.total, sim.present_or_maybe.right,
              sim.present_or_maybe.total);

  Tally real;
  if (!scannet.empty()) {
    const Room r = load_room(scannet, model, config);
    count_claims(r, standing_points(r.scene, poses_per_room, seed), real);
    std::printf("%s: %zu instances, certain %d/%d real\n", r.name.c_str(), r.seg.instances.size(),
                real.certain.right, real.certain.total);
    print_by_class("scannet certain real by class", real.certain_by_class);
  }
  cli::print_goal("certain_claims_real", sim.certain.percent(), "%", ">=", 95);
  cli::print_goal("find_present_right", sim.present.percent(), "%", ">=", 90);
  cli::print_goal("find_absent_says_no", sim.absent.percent(), "%", ">=", 95);
  if (!scannet.empty())
    cli::print_goal("scannet_certain_claims_real", real.certain.percent(), "%", ">=", 80);
  return 0;
}

}  // namespace

// A namespace-scope const has internal linkage: the extern declaration exports it.
extern const hida::cli::Command hida_bench_truth;
const hida::cli::Command hida_bench_truth = {
    "truth", "guidance: are certain claims real, does find answer right", &run};
