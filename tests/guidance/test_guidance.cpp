// Guidance on hand-built box scenes whose answers are worked out on paper.
#include <gtest/gtest.h>
#include <numbers>
#include <png.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "guidance/synthetic.hpp"
#include "guidance/topview.hpp"
#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "hida/core/pose.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/wording/wording.hpp"

namespace hida::guidance {
namespace {

using namespace wording;  // what guidance's reports are said as

using synthetic::Box;
constexpr int32_t kChair = 5, kTable = 7, kDesk = 14, kWall = 1;
constexpr double kSpacing = 0.02;

int cls(const char* name) { return *class_from_name(name); }

struct SceneBuilder {
  PointCloud cloud;
  SceneBuilder& box(Box b) {
    synthetic::add_box(cloud, b, kSpacing);
    return *this;
  }
  SceneBuilder& floor(double half = 5, std::function<bool(const Eigen::Vector2d&)> keep = {}) {
    synthetic::add_floor(cloud, {-half, -half}, {half, half}, 0.04, std::move(keep));
    return *this;
  }
  SceneModel build(const Settings& config = {}) const {
    return build_scene(cloud, instances_from_labels(cloud), Eigen::Vector3d::Zero(), config);
  }
};

Box chair_at(double x, double y, int id, double half = 0.25) {
  Box b;
  b.center = {x, y};
  b.half = {half, half};
  b.z0 = 0, b.z1 = 0.9;
  b.nyu40 = kChair;
  b.instance_id = id;
  return b;
}

// Every brief answer in this file goes through here: every sentence's short form must fit the
// brief word budget, and so must every chunk but for the essential sentences (the way to go)
// it carries.
void expect_brief_fits(const std::vector<Sentence>& sentences) {
  ASSERT_FALSE(sentences.empty());
  int essential = 0;
  for (const Sentence& s : sentences) {
    EXPECT_LE(count_words(s.brief), word_budget(Verbosity::brief)) << s.brief;
    if (s.essential) essential = std::max(essential, count_words(s.brief));
  }
  Speech brief(Verbosity::brief);
  std::string chunk = brief.say(sentences);
  EXPECT_LE(count_words(chunk), word_budget(Verbosity::brief) + essential) << chunk;
  while (brief.has_more()) {
    chunk = brief.more();
    EXPECT_LE(count_words(chunk), word_budget(Verbosity::brief) + essential) << chunk;
  }
}

// How many sentences say `part` in one of their forms.
int count_saying(const std::vector<Sentence>& said, const std::string& part,
                 std::string Sentence::*form = &Sentence::brief) {
  return static_cast<int>(std::count_if(said.begin(), said.end(), [&](const Sentence& s) {
    return (s.*form).find(part) != std::string::npos;
  }));
}

// The scene's objects with these scores by instance id (ground truth has score 1).
SceneModel with_scores(const PointCloud& cloud, const std::map<int, float>& score_of,
                       const Settings& config = {}) {
  std::vector<Instance> instances = instances_from_labels(cloud);
  for (Instance& i : instances)
    if (auto it = score_of.find(cloud.instance[i.points.front()]); it != score_of.end())
      i.score = it->second;
  return build_scene(cloud, instances, Eigen::Vector3d::Zero(), config, Confidence());
}

int object_with_id(const SceneModel& scene, int id) {
  for (size_t k = 0; k < scene.objects.size(); ++k)
    if (scene.objects[k].instance_id == id) return static_cast<int>(k);
  return -1;
}

TEST(Directions, SectorsAreClockHours) {
  EXPECT_EQ(sector_of_bearing(0), 0);
  EXPECT_EQ(sector_of_bearing(-90 * kDeg), 3);  // right
  EXPECT_EQ(sector_of_bearing(90 * kDeg), 9);   // left
  EXPECT_EQ(sector_of_bearing(180 * kDeg), 6);
  EXPECT_EQ(sector_of_bearing(-180 * kDeg), 6);
  EXPECT_EQ(sector_of_bearing(-14 * kDeg), 0);
  EXPECT_EQ(sector_of_bearing(-16 * kDeg), 1);
  EXPECT_EQ(sector_of_bearing(16 * kDeg), 11);
  for (int s = 0; s < kSectors; ++s) EXPECT_EQ(sector_of_bearing(bearing_of_sector(s)), s);
  EXPECT_EQ(direction_words(2, Directions::clock), "two o'clock");
  EXPECT_EQ(direction_words(0, Directions::clock), "twelve o'clock");
  EXPECT_EQ(direction_words(0, Directions::relative), "ahead");
  EXPECT_EQ(direction_words(11, Directions::relative), "slightly left");
  EXPECT_EQ(direction_words(6, Directions::relative), "behind");
}

// Distances as a person says them: no "1.0 metres", and centimetres under a metre.
TEST(Directions, DistancesInNaturalUnits) {
  EXPECT_EQ(distance_words(2.25, {}), "2.2 metres");  // one decimal (round half to even is fine)
  EXPECT_EQ(distance_words(2.0, {}), "2 metres");
  EXPECT_EQ(distance_words(1.01, {}), "1 metre");
  EXPECT_EQ(distance_words(0.96, {}), "1 metre");
  EXPECT_EQ(distance_words(0.84, {}), "80 centimetres");
  EXPECT_EQ(distance_words(0.43, {}), "40 centimetres");
  EXPECT_EQ(distance_words(0.02, {}), "10 centimetres");
}

// The wearer's units: whole feet; steps of the configured length, in halves up to three steps.
TEST(Directions, DistancesInFeetAndSteps) {
  const Phrasing feet{Directions::clock, Units::feet};
  EXPECT_EQ(distance_words(2.2, feet), "7 feet");
  EXPECT_EQ(distance_words(0.3, feet), "1 foot");
  EXPECT_EQ(distance_words(0.05, feet), "1 foot");  // never "0 feet"
  const Phrasing steps{Directions::clock, Units::steps, 0.8};
  EXPECT_EQ(distance_words(0.2, steps), "within a step");
  EXPECT_EQ(distance_words(0.4, steps), "half a step");
  EXPECT_EQ(distance_words(0.8, steps), "1 step");
  EXPECT_EQ(distance_words(1.2, steps), "1.5 steps");
  EXPECT_EQ(distance_words(4.0, steps), "5 steps");
  EXPECT_EQ(distance_words(4.0, {Directions::clock, Units::steps, 0.5}), "8 steps");
  // From the config, as hidad and `hida guide` build it; an unknown unit is an error.
  guidance::Settings settings;
  settings.units = "steps";
  settings.step_length_m = 0.5;
  EXPECT_EQ(distance_words(1.0, phrasing_of(settings)), "2 steps");
  settings.units = "parsecs";
  EXPECT_THROW(phrasing_of(settings), Error);
  EXPECT_STREQ(to_string(parse_units("feet")), "feet");
}

TEST(Directions, WearerPoseFromCameraLooksAlongOpticalAxis) {
  // Camera optical +z along floor +y, x right (-x floor), y down.
  Eigen::Isometry3d cam = Eigen::Isometry3d::Identity();
  cam.linear() << -1, 0, 0, 0, 0, 1, 0, -1, 0;
  cam.translation() = Eigen::Vector3d(1, 2, 0.9);
  const WearerPose p = wearer_pose_from_camera(cam);
  EXPECT_NEAR(p.x, 1, 1e-12);
  EXPECT_NEAR(p.y, 2, 1e-12);
  EXPECT_NEAR(p.yaw, 90 * kDeg, 1e-12);
}

TEST(Scene, NearestAndExtremePointsOfABoxAhead) {
  const SceneModel scene = SceneBuilder().floor().box(chair_at(2, 0, 1)).build();
  ASSERT_EQ(scene.objects.size(), 1u);
  EXPECT_EQ(scene.objects[0].class_index, cls("chair"));
  EXPECT_EQ(scene.objects[0].instance_id, 1);
  EXPECT_TRUE(scene.objects[0].in_band);
  const ObjectView v = view_object(scene, {0, 0, 0}, 0);
  // Front face at x = 1.75; footprint cells are 5 cm, so within half a cell diagonal.
  EXPECT_NEAR(v.distance_m, 1.75, 0.04);
  EXPECT_EQ(v.sector, 0);
  EXPECT_NEAR(v.extremes[0].x(), 1.75, 0.04);
  EXPECT_NEAR(v.extremes[1].x(), 2.25, 0.04);
  EXPECT_NEAR(v.extremes[2].y(), -0.25, 0.04);
  EXPECT_NEAR(v.extremes[3].y(), 0.25, 0.04);
  EXPECT_EQ(v.span_first, 0);
  EXPECT_EQ(v.span_last, 0);
}

TEST(Scene, WideObjectSpansSectorsLeftToRight) {
  Box table = chair_at(1.4, 0, 1);
  table.half = {0.4, 0.8};  // near face x = 1.0, y in [-0.8, 0.8]: +-38.7 degrees
  table.nyu40 = kTable;
  table.z1 = 0.75;
  const SceneModel scene = SceneBuilder().floor().box(table).build();
  const ObjectView v = view_object(scene, {0, 0, 0}, 0);
  EXPECT_NEAR(v.distance_m, 1.0, 0.04);
  EXPECT_EQ(v.span_first, 11);  // clockwise from eleven ...
  EXPECT_EQ(v.span_last, 1);    // ... to one o'clock
}

TEST(Scene, PoseUpdatesReexpressTheSameObject) {
  const SceneModel scene = SceneBuilder().floor().box(chair_at(2, 0, 1)).build();
  // Facing +y from the origin: the chair is on the right (three o'clock).
  EXPECT_EQ(view_object(scene, {0, 0, 90 * kDeg}, 0).sector, 3);
  // Standing beyond it, facing back towards the origin: ahead, 0.75 m.
  const ObjectView back = view_object(scene, {3, 0, 180 * kDeg}, 0);
  EXPECT_EQ(back.sector, 0);
  EXPECT_NEAR(back.distance_m, 0.75, 0.04);
  // Walking a circle of radius 1.5 around it, looking along +x: direction follows geometry.
  for (int i = 0; i < 72; ++i) {
    const double a = i * 5 * kDeg;
    const WearerPose p{2 + 1.5 * std::cos(a), 1.5 * std::sin(a), 0};
    const ObjectView v = view_object(scene, p, 0);
    const double bearing = std::atan2(-p.y, 2 - p.x);
    const double expected_distance =
        synthetic::distance_to_footprint(chair_at(2, 0, 1), {p.x, p.y});
    EXPECT_NEAR(v.distance_m, expected_distance, 0.04) << i;
    // Only bearings well inside a sector have a single right answer.
    const double in_sector = std::fmod(std::abs(-bearing / (30 * kDeg)) + 0.5, 1.0);
    if (in_sector > 0.2 && in_sector < 0.8) {
      EXPECT_EQ(v.sector, sector_of_bearing(bearing)) << i;
    }
  }
}

TEST(Scene, BandKeepsOverhangsAndDropsRugs) {
  Box top = chair_at(1.5, 0, 1);  // a table top on thin air (legs not sampled)
  top.nyu40 = kTable, top.z0 = 0.70, top.z1 = 0.75;
  Box rug = chair_at(-1.5, 0, 0, 0.5);
  rug.nyu40 = 0, rug.z0 = 0.0, rug.z1 = 0.02;
  Box head_high = chair_at(0, 1.5, 0);
  head_high.nyu40 = 0, head_high.z0 = 2.0, head_high.z1 = 2.2;
  const SceneModel scene = SceneBuilder().floor().box(top).box(rug).box(head_high).build();
  const OccupancyGrid& g = scene.grid;
  EXPECT_TRUE(g.at({1.5, 0}) & OccupancyGrid::kOccupied);
  EXPECT_FALSE(g.at({-1.5, 0}) & OccupancyGrid::kOccupied);
  EXPECT_FALSE(g.at({0, 1.5}) & OccupancyGrid::kOccupied);
  EXPECT_TRUE(g.at({-1.5, 0}) & OccupancyGrid::kObserved);
  EXPECT_FALSE(g.at({1.5, 0}) & OccupancyGrid::kUnclaimed);
}

TEST(Scene, UnclaimedGeometryKeepsItsWallNameButNeverFloor) {
  // Points above the ankle that no instance claims: labelled wall, they are a wall; labelled
  // floor, they are a mislabel and must not be spoken as "Floor, 0.6 metres".
  Box wall = chair_at(1.5, 0, 0);
  wall.nyu40 = 1;
  Box floor_blob = chair_at(-1.5, 0, 0);
  floor_blob.nyu40 = 2;
  const SceneModel scene = SceneBuilder().floor().box(wall).box(floor_blob).build();
  const OccupancyGrid& g = scene.grid;
  auto label = [&](double x, double y) {
    const Eigen::Vector2i c = g.cell_of({x, y});
    return int(g.label[size_t(g.index(c.x(), c.y()))]);
  };
  ASSERT_TRUE(g.at({-1.5, 0}) & OccupancyGrid::kUnclaimed);
  EXPECT_EQ(label(1.5, 0), 0);    // wall
  EXPECT_EQ(label(-1.5, 0), -1);  // an unnamed obstacle
}

TEST(Scene, RejectsInstancesOutsideTheCloud) {
  PointCloud cloud;
  synthetic::add_box(cloud, chair_at(1, 0, 1), kSpacing);
  std::vector<Instance> bad{{cls("chair"), 1.f, {0, static_cast<uint32_t>(cloud.size())}}};
  EXPECT_THROW(build_scene(cloud, bad, Eigen::Vector3d::Zero(), {}), Error);
}

TEST(Scene, StrayFarPointDoesNotBlowUpTheGrid) {
  SceneBuilder b;
  b.floor(2).box(chair_at(1, 0, 1));
  b.cloud.xyz.push_back({5000.f, -3000.f, 0.5f});
  b.cloud.semantic.push_back(0);
  b.cloud.instance.push_back(0);
  b.cloud.xyz.push_back({NAN, 0.f, 0.f});
  b.cloud.semantic.push_back(0);
  b.cloud.instance.push_back(0);
  const SceneModel scene = b.build();
  EXPECT_LE(scene.grid.width, 900);
  EXPECT_LE(scene.grid.height, 900);
}

// Chairs on a circle of radius 1.5 around the wearer, leaving one gap centred on `gap_bearing`.
SceneBuilder ring_with_gap(double gap_bearing_deg) {
  SceneBuilder b;
  b.floor();
  int id = 1;
  for (int a = 0; a < 360; a += 15) {
    const double off = std::remainder(a - gap_bearing_deg, 360.0);
    if (std::abs(off) < 30) continue;  // a gap about 1.2 m wide
    b.box(chair_at(1.5 * std::cos(a * kDeg), 1.5 * std::sin(a * kDeg), id++, 0.22));
  }
  return b;
}

TEST(Obstacles, TheGapInARingIsTheFreeDirection) {
  for (double gap : {-60.0, 0.0, 90.0, 150.0}) {
    const SceneModel scene = ring_with_gap(gap).build();
    const ObstacleReport rep = avoid_obstacles(scene, {0, 0, 0}, 2.0);
    ASSERT_EQ(rep.free.size(), 1u) << gap;
    EXPECT_EQ(rep.free[0].sector, sector_of_bearing(gap * kDeg)) << gap;
    EXPECT_NEAR(rep.free[0].bearing_rad, gap * kDeg, 5 * kDeg) << gap;
    EXPECT_FALSE(rep.blocked[sector_of_bearing(gap * kDeg)]);
    EXPECT_TRUE(rep.blocked[sector_of_bearing((gap + 180) * kDeg)]);
    ASSERT_FALSE(rep.obstacles.empty());
    // Axis-aligned chairs: the nearest corner of a diagonal one is 1.5 - 0.22 * sqrt(2) away.
    EXPECT_NEAR(rep.obstacles.front().distance_m, 1.5 - 0.22 * std::sqrt(2.0), 0.04);
    for (size_t i = 1; i < rep.obstacles.size(); ++i)
      EXPECT_LE(rep.obstacles[i - 1].distance_m, rep.obstacles[i].distance_m);
    const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
    EXPECT_EQ(said.front().brief,
              "Free at " + direction_words(sector_of_bearing(gap * kDeg), Directions::clock) + ".");
    expect_brief_fits(said);
    expect_brief_fits(describe(scene, rep, {Directions::relative}));
  }
}

TEST(Obstacles, ChairAheadSendsTheWearerAroundIt) {
  const SceneModel scene = SceneBuilder().floor().box(chair_at(1.0, 0, 1)).build();
  const ObstacleReport rep = avoid_obstacles(scene, {0, 0, 0}, 2.0);
  EXPECT_TRUE(rep.blocked[0]);
  ASSERT_FALSE(rep.free.empty());
  // The chair's front face is 0.75 m away, 0.25 m either side: it blocks
  // atan(0.25 / 0.75) + asin(0.325 / 0.79) = 42.7 degrees each side. The nearest sector centre
  // clear of that is two (or ten) o'clock, 60 degrees: the wearer walks what is named.
  EXPECT_NEAR(std::abs(rep.free[0].bearing_rad), 60 * kDeg, 1e-9);
  EXPECT_TRUE(rep.free[0].sector == 2 || rep.free[0].sector == 10);
  EXPECT_FALSE(rep.blocked[1]);  // 42.7 .. 45 degrees of one o'clock are passable
  EXPECT_FALSE(rep.blocked[11]);
  ASSERT_EQ(rep.obstacles.size(), 1u);
  EXPECT_EQ(rep.obstacles[0].class_index, cls("chair"));
  EXPECT_EQ(rep.obstacles[0].sector, 0);
  const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
  expect_brief_fits(said);
  // Out of range: the same chair no longer blocks.
  const ObstacleReport short_range = avoid_obstacles(scene, {0, 0, 0}, 0.5);
  EXPECT_FALSE(short_range.blocked[0]);
  EXPECT_TRUE(short_range.obstacles.empty());
  ASSERT_FALSE(short_range.free.empty());
  EXPECT_EQ(short_range.free[0].sector, 0);
}

TEST(Obstacles, ArmsReachObstacleIsSaidFirst) {
  const SceneModel scene = SceneBuilder().floor().box(chair_at(0.75, 0, 1)).build();
  const ObstacleReport rep = avoid_obstacles(scene, {0, 0, 0}, 2.0);
  const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
  EXPECT_EQ(said.front().brief, "Stop, chair, 50 centimetres, twelve o'clock.");
  expect_brief_fits(said);
}

TEST(Obstacles, UnrecognisedGeometryAndWallsAreObstaclesToo) {
  Box crate = chair_at(1.2, 0, 0);  // instance 0: nothing claimed it
  crate.nyu40 = 0;
  Box wall = chair_at(0, -1.0, 0);
  wall.half = {2.0, 0.05};
  wall.z1 = 2.5;
  wall.nyu40 = kWall;
  const SceneModel scene = SceneBuilder().floor().box(crate).box(wall).build();
  EXPECT_TRUE(scene.objects.empty());
  const ObstacleReport rep = avoid_obstacles(scene, {0, 0, 0}, 2.0);
  ASSERT_EQ(rep.obstacles.size(), 2u);
  EXPECT_EQ(rep.obstacles[0].class_index, 0);  // wall, 0.95 m to the right
  EXPECT_EQ(rep.obstacles[0].sector, 3);
  EXPECT_NEAR(rep.obstacles[0].distance_m, 0.95, 0.04);
  EXPECT_EQ(rep.obstacles[1].class_index, -1);
  EXPECT_EQ(rep.obstacles[1].sector, 0);
  EXPECT_TRUE(rep.blocked[0]);
  const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
  bool named_obstacle = false;
  for (const Sentence& s : said)
    named_obstacle |= s.brief == "Obstacle, " + distance_words(rep.obstacles[1].distance_m, {}) +
                                     ", twelve o'clock.";
  EXPECT_TRUE(named_obstacle);
  expect_brief_fits(said);
}

TEST(Obstacles, AWallAroundTheWearerSpansMoreThanAHalfTurn) {
  // A dead end: walls left, right and ahead, open behind. One connected unclaimed blob.
  SceneBuilder b;
  b.floor();
  for (double y : {-0.6, 0.6}) {
    Box side = chair_at(0.5, y, 0);
    side.half = {1.0, 0.05};
    side.z1 = 2.0;
    side.nyu40 = kWall;
    b.box(side);
  }
  Box end = chair_at(1.5, 0, 0);
  end.half = {0.05, 0.65};
  end.z1 = 2.0;
  end.nyu40 = kWall;
  const SceneModel scene = b.box(end).build();
  const ObstacleReport rep = avoid_obstacles(scene, {0, 0, 0}, 2.0);
  ASSERT_EQ(rep.obstacles.size(), 1u);
  EXPECT_EQ(rep.obstacles[0].class_index, 0);
  // From the back end of the left wall (bearing 130 degrees) clockwise to that of the right one.
  EXPECT_EQ(rep.obstacles[0].span_first, 8);
  EXPECT_EQ(rep.obstacles[0].span_last, 4);
  ASSERT_FALSE(rep.free.empty());
  EXPECT_EQ(rep.free[0].sector, 6);  // the only way out is back
  expect_brief_fits(describe(scene, rep, {Directions::clock}));
}

TEST(Obstacles, NoFreeWayFallsBackToUnscannedDirections) {
  // Chairs close around the front half and sides; the floor was only scanned ahead (x > -0.2).
  SceneBuilder b;
  b.floor(5, [](const Eigen::Vector2d& p) { return p.x() > -0.2; });
  int id = 1;
  for (int a = -120; a <= 120; a += 12)
    b.box(chair_at(1.2 * std::cos(a * kDeg), 1.2 * std::sin(a * kDeg), id++, 0.2));
  const SceneModel scene = b.build();
  const ObstacleReport rep = avoid_obstacles(scene, {0, 0, 0}, 2.0);
  EXPECT_TRUE(rep.free.empty());
  EXPECT_TRUE(rep.unscanned[6]);
  EXPECT_FALSE(rep.unscanned[0]);
  ASSERT_FALSE(rep.unscanned_fallback.empty());
  EXPECT_TRUE(std::find(rep.unscanned_fallback.begin(), rep.unscanned_fallback.end(), 6) !=
              rep.unscanned_fallback.end());
  for (int s : rep.unscanned_fallback) EXPECT_TRUE(s >= 4 && s <= 8) << s;
  const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
  EXPECT_EQ(said.front().brief.rfind("No free way; unscanned at ", 0), 0u) << said.front().brief;
  expect_brief_fits(said);
  expect_brief_fits(describe(scene, rep, {Directions::relative}));
}

TEST(Find, SynonymsAndPlurals) {
  EXPECT_EQ(class_from_spoken("couch"), cls("sofa"));
  EXPECT_EQ(class_from_spoken("fridge"), cls("refrigerator"));
  EXPECT_EQ(class_from_spoken("Bookcases"), cls("bookshelf"));
  EXPECT_EQ(class_from_spoken("shelves"), cls("bookshelf"));
  EXPECT_EQ(class_from_spoken("the nearest office chair"), cls("chair"));
  EXPECT_EQ(class_from_spoken("chest of drawers"), cls("cabinet"));
  EXPECT_EQ(class_from_spoken("shower curtain"), cls("shower curtain"));
  EXPECT_EQ(class_from_spoken("a table"), cls("table"));
  EXPECT_EQ(class_from_spoken("tables"), cls("table"));
  EXPECT_EQ(class_from_spoken("unicorn"), -1);
  EXPECT_EQ(class_from_spoken(""), -1);

  Request r = parse_request("Find a chair");
  EXPECT_EQ(r.kind, Request::Kind::find);
  EXPECT_EQ(r.name, "a chair");
  r = parse_request("Where is the fridge?");
  EXPECT_EQ(r.kind, Request::Kind::find);
  EXPECT_EQ(r.name, "the fridge");
  r = parse_request("where's my couch");
  EXPECT_EQ(r.kind, Request::Kind::find);
  EXPECT_EQ(class_from_spoken(r.name), cls("sofa"));
  EXPECT_EQ(parse_request("look for the desk").kind, Request::Kind::find);
  EXPECT_EQ(parse_request("obstacles").kind, Request::Kind::obstacles);
  EXPECT_EQ(parse_request("which way is free").kind, Request::Kind::obstacles);
  EXPECT_EQ(parse_request("more").kind, Request::Kind::more);
  EXPECT_EQ(parse_request("repeat").kind, Request::Kind::repeat);
  EXPECT_EQ(parse_request("find").kind, Request::Kind::unknown);
  EXPECT_EQ(parse_request("banana").kind, Request::Kind::unknown);
}

TEST(Find, StraightToTheNearestChair) {
  const SceneModel scene = SceneBuilder()
                               .floor()
                               .box(chair_at(2.0, 1.0, 1))
                               .box(chair_at(-3.0, 0, 2))
                               .box(chair_at(0, -4, 3))
                               .build();
  const FindReport rep = find_object(scene, {0, 0, 0}, "chair");
  ASSERT_GE(rep.object, 0);
  EXPECT_EQ(scene.objects[rep.object].instance_id, 1);
  const Eigen::Vector2d truth = synthetic::nearest_on_footprint(chair_at(2.0, 1.0, 1), {0, 0});
  EXPECT_NEAR(rep.view.distance_m, truth.norm(), 0.04);
  EXPECT_EQ(rep.view.sector, sector_of_bearing(std::atan2(truth.y(), truth.x())));  // 11 o'clock
  EXPECT_TRUE(rep.straight);
  EXPECT_TRUE(rep.on_the_way.empty());
  EXPECT_NEAR(rep.walking_m, truth.norm(), 0.2);
  const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
  EXPECT_EQ(said.front().brief,
            "Chair, " + distance_words(rep.view.distance_m, {}) + ", eleven o'clock.");
  EXPECT_EQ(said.front().full,
            "Found a chair, " + distance_words(rep.view.distance_m, {}) + ", at eleven o'clock.");
  expect_brief_fits(said);
}

// The beacon after a find, replayed along a walk: the wearer sets off with the chair ahead and
// to the left, walks past it facing +x, and then turns to face it. The pan is on the chair's
// side at every pose (left while it is left, centred when faced), the ticks speed up as it
// nears, and standing at it is "reached".
TEST(Beacon, PanFollowsTheBearingAlongAWalk) {
  const Box chair = chair_at(2.0, 1.0, 1);
  const SceneModel scene = SceneBuilder().floor().box(chair).build();
  const int object = find_object(scene, {0, 0, 0}, "chair").object;
  ASSERT_GE(object, 0);
  double last_interval = 2;
  for (double x = -1.0; x <= 3.5; x += 0.25) {
    const WearerPose pose{x, 0, 0};
    const BeaconCue cue = beacon_cue(scene, pose, object);
    // Toward the nearest point of the object as guidance sees it (a footprint from the scan's
    // points, so within a few degrees of the true box's).
    const Eigen::Vector2d seen = view_object(scene, pose, object).nearest;
    EXPECT_NEAR(cue.bearing_rad, std::atan2(seen.y(), seen.x()), 1e-9) << "at x " << x;
    const Eigen::Vector2d truth = synthetic::nearest_on_footprint(chair, {x, 0});
    EXPECT_NEAR(cue.bearing_rad, std::atan2(truth.y(), truth.x() - x), 0.1) << "at x " << x;
    EXPECT_LT(cue.pan, 0) << "the chair is on the left, at x " << x;
    EXPECT_DOUBLE_EQ(cue.pan, std::clamp(-cue.bearing_rad / (std::numbers::pi / 2), -1.0, 1.0));
    if (x <= 1.5) {  // nearing: ticks at least as fast as before
      EXPECT_LE(cue.interval_s, last_interval + 1e-9);
      last_interval = cue.interval_s;
    }
  }
  // Behind on the right: fully right, the side to turn to.
  EXPECT_EQ(beacon_cue(scene, {3.0, -1.0, -std::numbers::pi / 2}, object).pan, 1.0);
  const BeaconCue facing = beacon_cue(scene, {2.0, 0, std::numbers::pi / 2}, object);
  EXPECT_NEAR(facing.pan, 0, 0.05);
  EXPECT_FALSE(facing.reached);
  EXPECT_TRUE(beacon_cue(scene, {2.0, 0.6, std::numbers::pi / 2}, object).reached);
}

TEST(Find, TableInTheWayIsNamedAndWalkedAround) {
  Box table = chair_at(1.5, 0, 2);
  table.half = {0.3, 0.6};
  table.nyu40 = kTable;
  table.z1 = 0.75;
  const SceneModel scene = SceneBuilder().floor().box(chair_at(3.0, 0, 1)).box(table).build();
  const FindReport rep = find_object(scene, {0, 0, 0}, "find a chair");
  ASSERT_GE(rep.object, 0);
  EXPECT_EQ(scene.objects[rep.object].class_index, cls("chair"));
  EXPECT_NEAR(rep.view.distance_m, 2.75, 0.04);
  EXPECT_EQ(rep.view.sector, 0);
  ASSERT_EQ(rep.on_the_way.size(), 1u);
  EXPECT_EQ(rep.on_the_way[0].class_index, cls("table"));
  EXPECT_NEAR(rep.on_the_way[0].distance_m, 1.2, 0.04);
  EXPECT_FALSE(rep.straight);
  EXPECT_NE(rep.first_leg_sector, 0);  // around the table, left or right
  EXPECT_GT(rep.walking_m, 2.75);
  EXPECT_LT(rep.walking_m, 4.5);
  const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
  // The wearer's order: the target, where to head first, then what is on the way.
  ASSERT_GE(said.size(), 3u);
  EXPECT_EQ(said[1].brief.rfind(
                "Go " + direction_words(rep.first_leg_sector, Directions::clock) + " first, ", 0),
            0u)
      << said[1].brief;
  EXPECT_EQ(said[2].brief, "Attention, table on the way, 1.2 metres.");
  EXPECT_EQ(said[2].full, "Attention, a table in this direction, 1.2 metres.");
  expect_brief_fits(said);
  // However short the budget, the detour is said with the target, not left for "more".
  Speech brief(Verbosity::brief);
  const std::string first = brief.say(said);
  EXPECT_EQ(
      first.rfind("Chair, " + distance_words(rep.view.distance_m, {}) + ", twelve o'clock. Go ", 0),
      0u)
      << first;
  EXPECT_NE(first.find(" first, "), std::string::npos) << first;
}

// A weak network splits a chair into touching pieces (seat, back): the other piece is the same
// chair, not an obstacle on the way to it.
TEST(Find, APieceOfTheSameChairIsNotInTheWay) {
  const SceneModel scene = SceneBuilder()
                               .floor()
                               .box(chair_at(1.5, 0.0, 1, 0.2))
                               .box(chair_at(1.5, 0.41, 2, 0.2))
                               .build();
  const FindReport rep = find_object(scene, {0, 0, 0}, "chair");
  ASSERT_GE(rep.object, 0);
  EXPECT_TRUE(rep.on_the_way.empty()) << rep.on_the_way.size();
  EXPECT_TRUE(rep.straight);
}

// Two doors at the same distance on the way: one warning in the short form, both directions in
// the long one.
TEST(Find, TwinWarningsAreSaidOnce) {
  const SceneModel scene = SceneBuilder().floor().box(chair_at(3.0, 0, 1)).build();
  FindReport rep = find_object(scene, {0, 0, 0}, "chair");
  ASSERT_GE(rep.object, 0);
  Obstacle door;
  door.class_index = cls("door");
  door.distance_m = 0.4;
  door.sector = 1;
  rep.on_the_way = {door, door};
  rep.on_the_way[1].sector = 11;
  const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
  EXPECT_EQ(count_saying(said, "on the way"), 1);
  EXPECT_EQ(count_saying(said, "door in this direction", &Sentence::full), 2);
  Speech speech;
  const std::string first = speech.say(said);
  ASSERT_NE(first.find("on the way"), std::string::npos) << first;
  EXPECT_EQ(first.find("on the way"), first.rfind("on the way")) << first;
}

TEST(Find, WalkingDistanceBeatsStraightLineThroughAWall) {
  // A chair 2 m away behind a wall, another 3 m away in the open.
  Box wall = chair_at(1.0, 0, 0);
  wall.half = {0.05, 2.5};
  wall.z1 = 2.5;
  wall.nyu40 = kWall;
  const SceneModel scene =
      SceneBuilder().floor().box(wall).box(chair_at(2.25, 0, 1)).box(chair_at(0, 3.25, 2)).build();
  const FindReport rep = find_object(scene, {0, 0, 0}, "chair");
  ASSERT_GE(rep.object, 0);
  EXPECT_EQ(scene.objects[rep.object].instance_id, 2);
  EXPECT_EQ(rep.view.sector, 9);  // to the left
  EXPECT_TRUE(rep.straight);
}

TEST(Find, TableFallsBackToDesk) {
  Box desk = chair_at(2, 0, 1);
  desk.nyu40 = kDesk;
  const SceneModel scene = SceneBuilder().floor().box(desk).build();
  const FindReport rep = find_object(scene, {0, 0, 0}, "table");
  EXPECT_EQ(rep.asked_class, cls("table"));
  EXPECT_EQ(rep.found_class, cls("desk"));
  ASSERT_GE(rep.object, 0);
  const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
  EXPECT_EQ(said[0].brief, "No table, but a desk.");
  EXPECT_EQ(said[1].brief, "Desk, 1.8 metres, twelve o'clock.");
  expect_brief_fits(said);
}

TEST(Find, AbsentClassSaysWhatWasNotScanned) {
  // Scanned only ahead of the wearer; no chair anywhere.
  Box desk = chair_at(2, 0, 1);
  desk.nyu40 = kDesk;
  const SceneModel scene = SceneBuilder()
                               .floor(5, [](const Eigen::Vector2d& p) { return p.x() > 0.5; })
                               .box(desk)
                               .build();
  const FindReport rep = find_object(scene, {0, 0, 0}, "chair");
  EXPECT_EQ(rep.object, -1);
  EXPECT_TRUE(rep.unscanned[6]);
  EXPECT_FALSE(rep.unscanned[0]);
  const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
  expect_brief_fits(said);
  Speech detailed(Verbosity::detailed);
  EXPECT_NE(detailed.say(said).find("No chair in the scanned area; the part"), std::string::npos);
  Speech brief(Verbosity::brief);
  EXPECT_EQ(brief.say(said), "No chair in the scanned area.");
  EXPECT_NE(brief.more().find("unscanned"), std::string::npos);

  const FindReport unknown = find_object(scene, {0, 0, 0}, "unicorn");
  EXPECT_EQ(unknown.asked_class, -1);
  const std::vector<Sentence> unknown_said = describe(scene, unknown, {Directions::clock});
  EXPECT_EQ(unknown_said[0].brief, "I don't know a unicorn.");
  expect_brief_fits(unknown_said);
}

// A certain chair 2 m away beats a maybe-chair at 1 m; and an object below its class's maybe
// threshold is never named, only walked around.
TEST(Confidence, FindRanksCertainBeforeMaybe) {
  SceneBuilder b;
  b.floor().box(chair_at(1.25, 0, 1)).box(chair_at(0, 2.25, 2));
  const SceneModel scene = with_scores(b.cloud, {{1, 0.3f}, {2, 0.9f}});
  ASSERT_EQ(scene.objects[object_with_id(scene, 1)].certainty, Certainty::maybe);
  const FindReport rep = find_object(scene, {0, 0, 0}, "chair");
  ASSERT_GE(rep.object, 0);
  EXPECT_EQ(scene.objects[rep.object].instance_id, 2);
  EXPECT_EQ(rep.certainty, Certainty::certain);
  EXPECT_EQ(describe(scene, rep, {Directions::clock})[0].brief, "Chair, 2 metres, nine o'clock.");
  EXPECT_NE(to_json(scene, rep).find("\"certain\": true"), std::string::npos);

  // Below the maybe threshold: an obstacle, never "chair".
  const SceneModel weak = with_scores(b.cloud, {{1, 0.1f}, {2, 0.1f}});
  EXPECT_EQ(find_object(weak, {0, 0, 0}, "chair").object, -1);
  const ObstacleReport around = avoid_obstacles(weak, {0, 0, 0}, 2.0);
  ASSERT_FALSE(around.obstacles.empty());
  EXPECT_EQ(around.obstacles[0].class_index, -1);
  for (const Sentence& s : describe(weak, around, {Directions::clock}))
    EXPECT_EQ(s.full.find("hair"), std::string::npos) << s.full;
}

// "find the table" with no certain table says so, then offers the maybe; its JSON says
// "certain": false.
TEST(Confidence, OnlyAMaybeIsSaidAsMaybe) {
  Box table = chair_at(2, 0, 1);
  table.nyu40 = kTable;
  SceneBuilder b;
  b.floor().box(table);
  const SceneModel scene = with_scores(b.cloud, {{1, 0.35f}});
  const FindReport rep = find_object(scene, {0, 0, 0}, "find the table");
  ASSERT_GE(rep.object, 0);
  EXPECT_EQ(rep.certainty, Certainty::maybe);
  const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
  ASSERT_GE(said.size(), 2u);
  EXPECT_EQ(said[0].brief, "No certain table.");
  EXPECT_EQ(said[1].brief, "Maybe a table, 1.8 metres, twelve o'clock.");
  expect_brief_fits(said);
  Speech normal;
  EXPECT_EQ(normal.say(said), "No certain table. Maybe a table, 1.8 metres, twelve o'clock.");
  const std::string json = to_json(scene, rep);
  EXPECT_NE(json.find("\"certain\": false"), std::string::npos) << json;
  EXPECT_NE(json.find("\"certainty\": \"maybe\""), std::string::npos) << json;
}

// Thresholds: the config's list wins over the model's, the model's over the default; a maybe
// threshold above the certain one is lowered to it; bad lists are named config errors.
// The guidance section of a config file, read as the config loader reads it.
Settings parse_guidance(const std::string& yaml) {
  Settings s;
  std::vector<hida::settings::Section> sections{settings_section(s)};
  hida::settings::parse_sections(yaml, "t.yaml", sections);
  return s;
}

TEST(Confidence, ThresholdsComeFromConfigElseModelElseDefault) {
  std::vector<float> model_certain(kNumClasses, 0.7f), model_maybe(kNumClasses, 0.4f);
  model_certain[cls("bed")] = 1.5f;  // never certain
  model_maybe[cls("sink")] = 0.9f;   // above its certain 0.7
  const Confidence from_model = resolve_confidence({}, model_certain, model_maybe);
  EXPECT_EQ(from_model.source, "model");
  EXPECT_EQ(from_model.of(cls("chair"), 0.75f), Certainty::certain);
  EXPECT_EQ(from_model.of(cls("chair"), 0.5f), Certainty::maybe);
  EXPECT_EQ(from_model.of(cls("chair"), 0.3f), Certainty::unnamed);
  EXPECT_EQ(from_model.of(cls("bed"), 1.0f), Certainty::maybe);
  EXPECT_FLOAT_EQ(from_model.maybe[cls("sink")], 0.7f);
  EXPECT_EQ(from_model.of(-1, 1.0f), Certainty::unnamed);

  const Confidence fallback = resolve_confidence({}, {}, {});
  EXPECT_EQ(fallback.source, "default");
  EXPECT_FLOAT_EQ(fallback.certain[cls("chair")], kDefaultCertainScore);
  EXPECT_FLOAT_EQ(fallback.maybe[cls("chair")], kDefaultMaybeScore);

  std::string yaml = "guidance:\n  certain_thresholds: [";
  for (int c = 0; c < kNumClasses; ++c)
    yaml += std::string(c ? ", " : "") + (c == cls("chair") ? "0.95" : "0.6");
  yaml += "]\n";
  const Confidence mixed = resolve_confidence(parse_guidance(yaml), model_certain, model_maybe);
  EXPECT_EQ(mixed.source, "config/model");
  EXPECT_EQ(mixed.of(cls("chair"), 0.9f), Certainty::maybe);
  EXPECT_EQ(mixed.of(cls("bed"), 0.9f), Certainty::certain);
  auto error_of = [](const std::string& text) {
    try {
      parse_guidance(text);
    } catch (const Error& e) { return std::string(e.what()); }
    return std::string();
  };
  EXPECT_NE(error_of("guidance:\n  maybe_thresholds: [0.2, 0.3]\n")
                .find("guidance.maybe_thresholds: expected [] or a list of 20"),
            std::string::npos);
  EXPECT_NE(error_of("guidance:\n  certain_thresholds: 0.5\n").find("guidance.certain_thresholds"),
            std::string::npos);
  EXPECT_EQ(error_of("guidance:\n  certain_thresholds: []\n"), "");
}

// One phrase per physical obstacle: a desk and the pedestal the network called cabinet are one
// thing, and so are a door's fragments.
TEST(Obstacles, TouchingObjectsAreOneObstacle) {
  Box desk = chair_at(1.2, 0, 1);
  desk.nyu40 = kDesk, desk.half = {0.3, 0.5};
  Box cabinet = chair_at(1.2, 0.7, 2, 0.2);
  cabinet.nyu40 = 3;
  Box door_a = chair_at(0, -1.3, 3, 0.2), door_b = chair_at(0.42, -1.3, 4, 0.2);
  door_a.nyu40 = door_b.nyu40 = 8;
  const SceneModel scene =
      SceneBuilder().floor().box(desk).box(cabinet).box(door_a).box(door_b).build();
  const ObstacleReport rep = avoid_obstacles(scene, {0, 0, 0}, 2.0);
  ASSERT_EQ(rep.obstacles.size(), 2u);
  const std::vector<Sentence> said = describe(scene, rep, {Directions::clock});
  EXPECT_EQ(count_saying(said, "esk"), 1);
  EXPECT_EQ(count_saying(said, "oor"), 1);
  bool merged = false;
  for (const Sentence& s : said)
    merged |= s.brief.rfind("Desk and cabinet, 90 centimetres, ", 0) == 0;
  EXPECT_TRUE(merged) << said.size();
  expect_brief_fits(said);
  EXPECT_NE(to_json(scene, rep).find("\"objects\""), std::string::npos);
}

// The summary names certain objects only, doors first, by where they are around the wearer.
TEST(Summary, CertainObjectsOnlyDoorsFirstWithWhere) {
  Box door = chair_at(-2.0, 0, 1, 0.3);
  door.nyu40 = 8;
  Box table = chair_at(0, -2.0, 4);
  table.nyu40 = kTable;
  SceneBuilder b;
  b.floor()
      .box(chair_at(0, 2.0, 2))
      .box(chair_at(0.8, 2.6, 3))
      .box(door)
      .box(table)
      .box(chair_at(2.5, 0, 5));
  const SceneModel scene = with_scores(b.cloud, {{4, 0.3f}, {5, 0.05f}});
  const WearerPose pose{0, 0, 0};
  EXPECT_EQ(summary_words(scene, pose),
            "A door behind you. Two chairs on your left. Unsure of 1 more thing.");
  const std::string json = summary_json(scene, pose, summary_words(scene, pose));
  EXPECT_NE(json.find("\"where\": \"behind you\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"certain\": false"), std::string::npos) << json;
  const SceneModel none =
      with_scores(b.cloud, {{1, 0.1f}, {2, 0.1f}, {3, 0.1f}, {4, 0.1f}, {5, 0.1f}});
  EXPECT_EQ(summary_words(none, pose), "Nothing recognised for certain.");
}

TEST(Speech, BudgetsMoreAndRepeat) {
  const std::vector<Sentence> s = {
      {"Free at one o'clock.", "The way is free at one o'clock, clear for 2.0 metres."},
      {"Chair, 0.8 metres, twelve o'clock.", "Chair at twelve o'clock, 0.8 metres."},
      {"Table, 1.5 metres, two o'clock.",
       "Table at two o'clock, 1.5 metres, between one and three o'clock."},
      {"Sofa, 1.9 metres, nine o'clock.", "Sofa at nine o'clock, 1.9 metres."}};
  expect_brief_fits(s);
  Speech brief(Verbosity::brief);
  EXPECT_EQ(brief.say(s), "Free at one o'clock.");
  EXPECT_EQ(brief.repeat(), "Free at one o'clock.");
  EXPECT_EQ(brief.more(), "Chair, 0.8 metres, twelve o'clock.");
  EXPECT_EQ(brief.repeat(), "Chair, 0.8 metres, twelve o'clock.");
  brief.more();
  brief.more();
  EXPECT_FALSE(brief.has_more());
  EXPECT_EQ(brief.more(), "Nothing more.");

  Speech normal(Verbosity::normal);
  const std::string first = normal.say(s);
  EXPECT_EQ(
      first,
      "Free at one o'clock. Chair, 0.8 metres, twelve o'clock. Table, 1.5 metres, two o'clock. "
      "Sofa, 1.9 metres, nine o'clock.");  // 19 words
  EXPECT_FALSE(normal.has_more());
  Speech detailed(Verbosity::detailed);
  EXPECT_LE(count_words(detailed.say(s)), 40);
  EXPECT_NE(detailed.repeat().find("clear for 2.0 metres"), std::string::npos);

  EXPECT_EQ(parse_verbosity("brief"), Verbosity::brief);
  EXPECT_THROW(parse_verbosity("chatty"), Error);
  EXPECT_THROW(parse_directions("compass"), Error);
}

// Labels of objects close together are moved apart, never drawn over each other, and stay in
// the picture; earlier labels (certain objects) keep their place.
TEST(TopView, LabelsDoNotOverlap) {
  std::vector<LabelBox> wanted;
  for (int i = 0; i < 12; ++i) wanted.push_back({100 + i, 100, 60, 14});  // a crowd at one spot
  wanted.push_back({-30, -5, 60, 14});                                    // off the corner
  const auto placed = place_labels(wanted, 400, 300);
  ASSERT_EQ(placed.size(), wanted.size());
  ASSERT_TRUE(placed[0]);
  EXPECT_EQ(placed[0]->x, 100);
  EXPECT_EQ(placed[0]->y, 100);
  int drawn = 0;
  for (size_t i = 0; i < placed.size(); ++i) {
    if (!placed[i]) continue;
    ++drawn;
    const LabelBox& a = *placed[i];
    EXPECT_GE(a.x, 0);
    EXPECT_GE(a.y, 0);
    EXPECT_LE(a.x + a.w, 400);
    EXPECT_LE(a.y + a.h, 300);
    for (size_t j = 0; j < i; ++j)
      if (placed[j]) {
        const LabelBox& b = *placed[j];
        EXPECT_FALSE(a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h)
            << i << " overlaps " << j;
      }
  }
  EXPECT_GE(drawn, 10);  // room around the crowd for most of them
  ASSERT_TRUE(placed.back());
  EXPECT_EQ(placed.back()->x, 0);  // moved into the picture
}

TEST(TopView, WritesAPng) {
  const SceneModel scene = ring_with_gap(30).box(chair_at(3, 0, 99)).build();
  const WearerPose pose{0, 0, 10 * kDeg};
  const ObstacleReport rep = avoid_obstacles(scene, pose, 2.0);
  const FindReport found = find_object(scene, pose, "chair");
  std::filesystem::create_directories(HIDA_TEST_TMP);
  const std::string path = std::string(HIDA_TEST_TMP) + "/top.png";
  write_top_view(path, scene, pose, &rep, &found);
  // It decodes, and it is a picture: the room's walls and the chair are drawn on a background.
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  ASSERT_TRUE(png_image_begin_read_from_file(&image, path.c_str())) << image.message;
  image.format = PNG_FORMAT_RGB;
  std::vector<uint8_t> rgb(PNG_IMAGE_SIZE(image));
  ASSERT_TRUE(png_image_finish_read(&image, nullptr, rgb.data(), 0, nullptr)) << image.message;
  EXPECT_GE(image.width, 200u);
  EXPECT_GE(image.height, 200u);
  // The legend and scale bar sit on a white band below the plan (whose background is grey).
  const size_t last_row = size_t(image.height - 1) * image.width * 3;
  EXPECT_EQ(rgb[last_row], 255);
  EXPECT_EQ(rgb[last_row + 1], 255);
  std::set<std::array<uint8_t, 3>> colours;
  for (size_t i = 0; i + 2 < rgb.size(); i += 3) colours.insert({rgb[i], rgb[i + 1], rgb[i + 2]});
  EXPECT_GE(colours.size(), 4u) << "a blank or single-colour image";
  EXPECT_THROW(write_top_view("/nonexistent-dir/x.png", scene, pose, &rep, nullptr), Error);
  // The JSON carries the same facts.
  EXPECT_NE(to_json(scene, rep).find("\"free\""), std::string::npos);
  EXPECT_NE(to_json(scene, found).find("\"on_the_way\""), std::string::npos);
}

}  // namespace
}  // namespace hida::guidance
