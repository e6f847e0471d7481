// Guidance: what the wearer hears. A top-view model of a segmented scan (built once per scan),
// questions answered for any wearer pose (obstacles around me, where is the chair), and the
// short sentences, JSON and top-view picture that carry the answers.
//
// Frames: the floor frame is the segmented cloud's (z up, floor at z = 0). The wearer's frame
// is +x ahead, +y left. Directions are 12 clock sectors of 30 degrees: sector 0 is 12 o'clock
// (straight ahead), sector k is k o'clock, 3 o'clock is to the right.
//
// Cost model: build_scene() is one pass over the points (milliseconds for 200k points). Every
// per-pose query works on the top-view model only, so it can be rerun at tracking rate as the
// wearer moves; find_object() additionally runs one Dijkstra over the occupancy grid. Queries
// only read the model, so any number of threads may ask at once.
#pragma once

#include <numbers>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>
#include <Eigen/Geometry>

#include "hida/core/settings.hpp"
#include "hida/core/instance.hpp"
#include "hida/core/labels.hpp"
#include "hida/core/point_cloud.hpp"

namespace hida::guidance {

inline constexpr int kSectors = 12;
inline constexpr double kSectorRad = std::numbers::pi / 6;
inline constexpr double kCellM = 0.05;  // occupancy grid resolution

// Where the wearer stands and looks, in the floor frame.
struct WearerPose {
  double x = 0, y = 0;
  double yaw = 0;  // heading of +x (ahead), radians, counter-clockwise from the floor's +x
};
// The wearer's heading from a camera pose in the floor frame (optical +z forward, projected).
WearerPose wearer_pose_from_camera(const Eigen::Isometry3d& floor_from_camera);

// Bearing in the wearer's frame (radians, left positive, in (-pi, pi]) -> clock sector.
int sector_of_bearing(double bearing_rad);
// Centre bearing of a sector.
double bearing_of_sector(int sector);
// The quarter around the wearer a sector lies in, three sectors each: "ahead", "on your right",
// "behind you", "on your left" (the scan summary's words and its JSON's "where").
const char* region_words(int sector);

// Top-view occupancy of the scan: which cells were observed (any point up to head height,
// floor included) and which hold something between ankle and head height.
struct OccupancyGrid {
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();  // floor-frame corner of cell (0, 0)
  int width = 0, height = 0;
  enum : uint8_t { kObserved = 1, kOccupied = 2, kUnclaimed = 4 };  // kUnclaimed: no instance
  std::vector<uint8_t> flags;  // width * height, row-major (row = y)
  std::vector<int8_t> label;   // class index of the unclaimed occupying points, -1 unknown

  bool contains(int cx, int cy) const { return cx >= 0 && cy >= 0 && cx < width && cy < height; }
  int index(int cx, int cy) const { return cy * width + cx; }
  Eigen::Vector2i cell_of(const Eigen::Vector2d& floor_xy) const;
  Eigen::Vector2d center_of(int cx, int cy) const;
  uint8_t at(const Eigen::Vector2d& floor_xy) const;  // 0 outside the grid
};

// How sure guidance is of an object's class, from its instance score and its class's
// thresholds: certain objects are named as facts, "maybe" ones only as "maybe a table", and the
// rest are obstacles from their geometry alone, never named.
enum class Certainty : uint8_t { unnamed, maybe, certain };

// The fallback for a model whose weights file carries no thresholds (and a config that sets
// none): the same for every class. A ScoreNet score is trained towards (IoU - 0.25) / 0.5, so
// 0.5 is an instance that overlaps its object by about a half.
inline constexpr float kDefaultCertainScore = 0.5f;
inline constexpr float kDefaultMaybeScore = 0.2f;

// The guidance section of config/hida.yaml.
struct Settings {
  double range_m = 2.0;              // obstacle-avoidance range, within settings::kObstacleRangeM
  double body_width_m = 0.6;         // narrowest gap worth suggesting
  double ankle_height_m = 0.10;      // occupancy band above the floor ...
  double head_height_m = 1.90;       // ... that a walking person collides with
  std::string wording = "clock";     // "clock" (two o'clock) or "relative" (ahead / left / ...)
  std::string verbosity = "normal";  // "brief" | "normal" | "detailed"
  std::string units = "metres";      // distances in "metres" | "feet" | "steps"
  double step_length_m = 0.7;        // one of the wearer's steps, for units "steps"
  // Per class (kClasses order): the instance score above which an object is named as certain,
  // and the lower one above which it is said as "maybe". Empty: the model's own (its weights
  // file's metadata), else kDefaultCertainScore / kDefaultMaybeScore.
  std::vector<double> certain_thresholds;
  std::vector<double> maybe_thresholds;
};
settings::Section settings_section(Settings& s);

struct Confidence {
  std::array<float, kNumClasses> certain, maybe;  // per class: score > certain[c] is certain
  std::string source = "default";                 // "config", "model", "default" or a mix
  Confidence();                                   // the default thresholds
  Certainty of(int class_index, float score) const;
};
// The thresholds in force: each list from the config where it sets one, else the model's
// metadata (nn::Model::certain_thresholds), else the default. A maybe threshold above its
// certain one is lowered to it. Logs once per process when the model has none to give.
Confidence resolve_confidence(const Settings& config, const std::vector<float>& model_certain,
                              const std::vector<float>& model_maybe);

// One recognised object seen from above.
struct SceneObject {
  int class_index = -1;  // kClasses
  float score = 0;
  Certainty certainty = Certainty::certain;
  int group = 0;        // objects that touch (within 10 cm) share a group: one physical thing
  int instance_id = 0;  // the cloud's per-point instance id where it has one, else index + 1
  std::vector<Eigen::Vector2f> footprint;  // floor-frame centres of the cells its points cover
  std::vector<Eigen::Vector2f> hull;       // their convex hull, counter-clockwise: extreme
                                           // points and angular spans lie on it
  Eigen::Vector2f centroid = Eigen::Vector2f::Zero();
  float min_z = 0, max_z = 0;
  bool in_band = false;  // has points between ankle and head height (something to walk into)
};

struct SceneModel {
  OccupancyGrid grid;
  std::vector<SceneObject> objects;
  Eigen::Vector3d scan_origin = Eigen::Vector3d::Zero();
  Settings config;
  Confidence confidence;
};

// One pass over the cloud (floor frame) and its instances. Throws hida::Error for an instance
// index outside the cloud or a cloud with non-finite coordinates only. Without `confidence`,
// the config's thresholds or the default (ground truth, score 1, is certain either way).
SceneModel build_scene(const PointCloud& cloud, const std::vector<Instance>& instances,
                       const Eigen::Vector3d& scan_origin, const Settings& config);
SceneModel build_scene(const PointCloud& cloud, const std::vector<Instance>& instances,
                       const Eigen::Vector3d& scan_origin, const Settings& config,
                       const Confidence& confidence);

// An object as the wearer sees it from one pose (wearer frame, the paper's five points).
struct ObjectView {
  int object = -1;          // index into SceneModel::objects
  Eigen::Vector2d nearest;  // nearest footprint point, wearer frame (x ahead, y left)
  double distance_m = 0;
  int sector = 0;                           // of the nearest point
  std::array<Eigen::Vector2d, 4> extremes;  // min x, max x, min y, max y
  int span_first = 0, span_last = 0;        // occupied sectors, clockwise first..last
};
std::vector<ObjectView> view_objects(const SceneModel& scene, const WearerPose& pose);
ObjectView view_object(const SceneModel& scene, const WearerPose& pose, int object);

// Something in the way: one physical thing -- recognised objects that touch (a desk and the
// pedestal the network calls cabinet, a door's fragments) merged into one -- or occupied cells
// no instance claimed (walls and unrecognised things), grouped into connected blobs.
struct Obstacle {
  int object = -1;           // the nearest of `objects`; -1 for unclaimed geometry
  std::vector<int> objects;  // every recognised object merged into it, nearest first
  int class_index = -1;      // what it is called: its nearest certain object's class, else its
                             // nearest maybe one's; -1: unrecognised ("obstacle"); 0 = wall for
                             // unclaimed wall points
  Certainty certainty = Certainty::certain;  // of that name (maybe: "maybe a desk")
  double distance_m = 0;
  int sector = 0;
  int span_first = 0, span_last = 0;
  Eigen::Vector2d nearest = Eigen::Vector2d::Zero();  // wearer frame
};

struct FreeDirection {
  double bearing_rad = 0;  // where to walk (wearer frame), with margin from the gap's edges
  int sector = 0;
  double width_rad = 0;  // angular width of the passable gap it lies in
};

struct ObstacleReport {
  WearerPose pose;
  double range_m = 0;
  std::vector<Obstacle> obstacles;         // within range, nearest first
  std::array<bool, kSectors> blocked{};    // no body-wide passage to range in the sector
  std::array<bool, kSectors> unscanned{};  // the scan saw (almost) nothing there
  std::vector<FreeDirection> free;         // scanned, body-wide passable; nearest ahead first
  std::vector<int> unscanned_fallback;     // when `free` is empty: unscanned, not blocked
};
ObstacleReport avoid_obstacles(const SceneModel& scene, const WearerPose& pose, double range_m);

// The words of a request, lower case, letters only: "Where's the Fridge?" -> where, s, the, fridge.
std::vector<std::string> request_words(std::string_view text);
// The class a spoken name means ("couch" -> sofa, "fridge" -> refrigerator, plurals), or -1.
int class_from_spoken(std::string_view word);

struct FindReport {
  std::string asked;     // the name as requested ("couch")
  int asked_class = -1;  // -1: not a class we know
  int found_class = -1;  // differs from asked_class after the table <-> desk fallback
  int object = -1;       // index into SceneModel::objects; -1: none in the scan
  Certainty certainty = Certainty::unnamed;  // of the found object: a certain one of the asked
      // class, else a certain one of the fallback class, else a maybe
  ObjectView view;               // of the found object
  double walking_m = -1;         // along the planned path; -1 when no path was found
  bool straight = true;          // nothing stands in the body-wide straight corridor to it
  double first_leg_bearing = 0;  // where to head first (== view's bearing when straight)
  int first_leg_sector = 0;
  double first_leg_m = 0;
  std::vector<Obstacle> on_the_way;   // in the body-wide corridor to it, nearest first
  std::vector<Eigen::Vector2d> path;  // floor frame, wearer to object
  std::array<bool, kSectors> unscanned{};
};
// Finds the nearest object of the named class by walking distance (milliseconds: one Dijkstra
// per tier), certain objects before maybe ones: a certain chair 2 m away beats a maybe at 1 m.
// To follow it as the wearer moves, call view_object(scene, pose, report.object) per pose.
FindReport find_object(const SceneModel& scene, const WearerPose& pose, std::string_view name);

// The beacon after a find: a tick panned toward the found object from where the wearer stands
// now, recomputed as they turn and walk.
inline constexpr double kBeaconReachedM = 0.5;  // as close as a hand reaches
struct BeaconCue {
  double bearing_rad = 0;  // to the object's nearest point, wearer frame, left positive
  double distance_m = 0;
  // -1 all left .. 1 all right: -bearing / 90 degrees, clamped, so that an object behind sounds
  // fully on the side to turn to, and ahead sounds centred.
  double pan = 0;
  double interval_s = 1;  // between ticks: 0.25 s within a metre, up to 1 s from 4 m
  bool reached = false;   // within kBeaconReachedM
};
BeaconCue beacon_cue(const SceneModel& scene, const WearerPose& pose, int object);

// A typed or recognised request: "obstacles", "find a chair", "where is the fridge", "more",
// "repeat".
struct Request {
  enum class Kind { obstacles, find, more, repeat, unknown } kind = Kind::unknown;
  std::string name;  // for find: the object's name as said
};
Request parse_request(std::string_view text);

// The data behind an answer, as JSON text (for `hida guide`, saved scans and the control socket).
// Every object named carries "certain": true|false.
std::string to_json(const SceneModel&, const ObstacleReport&);
std::string to_json(const SceneModel&, const FindReport&);
// The summary: what was said (`said`, wording::summary_words) and every object with its class,
// score and certainty.
std::string summary_json(const SceneModel&, const WearerPose&, std::string_view said);

// Top view for a sighted helper: floor plan, objects with labels, the wearer, the 12 sectors
// within range (blocked ones shaded) and the free direction or the path to a found object.
// Either report may be null. Written atomically; throws hida::Error on failure.
void write_top_view(const std::string& png_path, const SceneModel&, const WearerPose&,
                    const ObstacleReport* obstacles, const FindReport* found);

}  // namespace hida::guidance
