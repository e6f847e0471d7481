// Guidance on simulated rooms (ground-truth segmentation): what it says matches the boxes.
#include <numbers>
#include <gtest/gtest.h>

#include <cmath>

#include "guidance/geometry.hpp"
#include "guidance/synthetic.hpp"
#include "hida/core/labels.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/wording/wording.hpp"
#include "hida/sim/sim.hpp"

namespace hida::guidance {
namespace {

using namespace wording;  // what guidance's reports are said as

TEST(SimRooms, FoundObjectsMatchTheirBoxesFromTheDoorway) {
  int checked = 0;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    const sim::Room room = sim::generate_room(seed);
    const PointCloud cloud = room.surface_samples(0.03);
    const Eigen::Vector3d door = room.doorway.translation();
    const SceneModel scene = build_scene(cloud, instances_from_labels(cloud), door, {});
    // At the doorway, looking into the room.
    const Eigen::Vector3d ahead = room.doorway.linear().col(0);
    const WearerPose pose{door.x(), door.y(), std::atan2(ahead.y(), ahead.x())};
    const WearerFrame frame(pose);
    for (const char* name : {"chair", "table", "bed", "sofa", "toilet", "cabinet"}) {
      const FindReport rep = find_object(scene, pose, name);
      const int cls = *class_from_name(name);
      const bool present = std::any_of(
          room.objects.begin(), room.objects.end(),
          [&](const sim::RoomObject& o) { return class_from_nyu40(o.nyu40_id) == cls; });
      if (!present && cls != *class_from_name("table")) {
        EXPECT_EQ(rep.object, -1) << seed << " " << name;
        continue;
      }
      if (rep.object < 0) continue;  // a table asked for where there is neither table nor desk
      const sim::RoomObject* truth = room.object(scene.objects[rep.object].instance_id);
      ASSERT_NE(truth, nullptr);
      EXPECT_EQ(class_from_nyu40(truth->nyu40_id), rep.found_class);
      const Eigen::Vector2d p =
          synthetic::nearest_on_footprint(synthetic::box_of(*truth), {pose.x, pose.y});
      EXPECT_NEAR(rep.view.distance_m, (p - Eigen::Vector2d(pose.x, pose.y)).norm(), 0.2)
          << seed << " " << name;
      const Eigen::Vector2d q = frame.to_wearer(p);
      const int d =
          std::abs(rep.view.sector - sector_of_bearing(std::atan2(q.y(), q.x()))) % kSectors;
      EXPECT_LE(std::min(d, kSectors - d), 1) << seed << " " << name;
      for (const Sentence& s : describe(scene, rep, {Directions::clock}))
        EXPECT_LE(count_words(s.brief), word_budget(Verbosity::brief)) << s.brief;
      ++checked;
    }
    // From the doorway, the room is ahead: obstacle avoidance finds a way in, not out the door.
    const ObstacleReport obstacles = avoid_obstacles(scene, pose, 2.0);
    ASSERT_FALSE(obstacles.free.empty()) << seed;
    EXPECT_TRUE(std::abs(obstacles.free[0].bearing_rad) < std::numbers::pi / 2) << seed;
    for (const Sentence& s : describe(scene, obstacles, {Directions::relative}))
      EXPECT_LE(count_words(s.brief), word_budget(Verbosity::brief)) << s.brief;
  }
  EXPECT_GE(checked, 8);
}

}  // namespace
}  // namespace hida::guidance
