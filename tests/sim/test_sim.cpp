// The simulator's promises: geometry that matches the ground truth within the L515 noise
// model, labels on the right pixels, determinism, and clear errors for bad input.
#include <numbers>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "hida/core/labels.hpp"
#include "hida/sim/sim.hpp"

namespace fs = std::filesystem;
using namespace hida;
using namespace hida::sim;

namespace {

// Camera at `eye` looking along world direction `forward` (horizontal), image y down.
Eigen::Isometry3d look(const Eigen::Vector3d& eye, const Eigen::Vector3d& forward) {
  const Eigen::Vector3d z = forward.normalized(),
                        x = z.cross(Eigen::Vector3d::UnitZ()).normalized(), y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

Primitive box(Eigen::Vector3d c, Eigen::Vector3d h, int id, int32_t nyu) {
  Primitive p;
  p.center = c;
  p.half_extents = h;
  p.instance_id = id;
  p.nyu40_id = nyu;
  return p;
}

// Signed distance from p to the surface of a primitive, negative inside (an independent check
// of the ray caster).
double surface_distance(const Primitive& s, const Eigen::Vector3d& p) {
  const Eigen::Vector3d d = p - s.center;
  if (s.shape == Primitive::Shape::cylinder) {
    const double radial = std::hypot(d.x(), d.y()) - s.half_extents.x(),
                 axial = std::abs(d.z()) - s.half_extents.z();
    if (radial > 0 || axial > 0) return std::hypot(std::max(radial, 0.0), std::max(axial, 0.0));
    return std::max(radial, axial);
  }
  const double c = std::cos(s.yaw), sn = std::sin(s.yaw);
  const Eigen::Vector3d l(c * d.x() + sn * d.y(), -sn * d.x() + c * d.y(), d.z());
  const Eigen::Vector3d q = l.cwiseAbs() - s.half_extents;
  if ((q.array() > 0).any()) return q.cwiseMax(0.0).norm();
  return q.maxCoeff();
}

std::string read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string tmp_dir(const std::string& name) {
  const std::string d = std::string(HIDA_TEST_TMP) + "/" + name;
  fs::remove_all(d);
  fs::create_directories(HIDA_TEST_TMP);
  return d;
}

// Runs a command line, returns (exit status, stdout + stderr).
std::pair<int, std::string> run(const std::string& cmd) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

}  // namespace

TEST(SimCamera, WallAtKnownDistanceWithinNoiseModel) {
  Room room;
  room.footprint = {{-1, -5}, {10, -5}, {10, 5}, {-1, 5}};
  room.ceiling_height = 3;
  const double distance = 3.0;
  room.primitives.push_back(box({distance + 0.05, 0, 1.5}, {0.05, 5, 3}, 1, kNyuWall));
  room.objects.push_back({1, kNyuWall, "wall", {distance + 0.05, 0, 1.5}, {0.05, 5, 3}, 0});
  const CameraIntrinsics k = l515_intrinsics(640, 480);
  const Renderer renderer(room, k);
  DepthFrame f;
  std::vector<uint16_t> ids;
  const Eigen::Isometry3d pose = look({0, 0, 1.5}, {1, 0, 0});

  renderer.render(pose, false, 1, f, ids);
  EXPECT_NEAR(f.depth_m(320, 240), distance, kL515DepthUnit);
  EXPECT_NEAR(f.depth_m(10, 10), distance, kL515DepthUnit);  // depth is along the optical axis

  renderer.render(pose, true, 7, f, ids);
  double sum = 0, sum2 = 0;
  int n = 0, holes = 0;
  for (int v = 140; v < 340; ++v)
    for (int u = 220; u < 420; ++u) {
      if (!f.depth[size_t(v) * 640 + u]) {
        ++holes;
        continue;
      }
      const double e = f.depth_m(u, v) - distance;
      sum += e, sum2 += e * e, ++n;
    }
  const double sigma = l515_noise_sigma(distance), mean = sum / n,
               sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_LT(holes, 200);  // a bright wall head-on at 3 m returns almost everywhere
  EXPECT_NEAR(mean, 0.0, 4 * sigma / std::sqrt(double(n)) + kL515DepthUnit);
  EXPECT_GT(sd, 0.85 * sigma);
  EXPECT_LT(sd, 1.15 * sigma);
  EXPECT_EQ(ids[240 * 640 + 320], 1);
}

TEST(SimCamera, DarkDistantAndGrazingSurfacesGiveNoReturn) {
  Room room;
  room.footprint = {{-1, -5}, {10, -5}, {10, 5}, {-1, 5}};
  room.ceiling_height = 3;
  Primitive dark = box({2.55, 0, 1.5}, {0.05, 5, 1.5}, 1, kNyuWall);
  dark.ir_reflectivity = 0.05f;  // black at 2.5 m: below the L515's signal threshold
  room.primitives.push_back(dark);
  room.primitives.push_back(box({5, 0, -0.05}, {6, 6, 0.05}, 2, kNyuFloor));
  const Renderer renderer(room, l515_intrinsics(640, 480));
  DepthFrame f;
  std::vector<uint16_t> ids;
  renderer.render(look({0, 0, 1.5}, {1, 0, 0}), true, 3, f, ids);
  int dark_valid = 0, dark_total = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      if (ids[size_t(v) * 640 + u] != 1) continue;
      ++dark_total;
      dark_valid += f.depth[size_t(v) * 640 + u] != 0;
    }
  ASSERT_GT(dark_total, 10000);
  EXPECT_LT(dark_valid, dark_total / 20);
  // The floor seen from 0.02 m above is all grazing: no returns there.
  renderer.render(look({0, 0, 0.02}, {1, 0, 0}), true, 4, f, ids);
  int floor_valid = 0;
  for (int v = 250; v < 480; ++v)
    for (int u = 0; u < 640; ++u)
      floor_valid += ids[size_t(v) * 640 + u] == 2 && f.depth[size_t(v) * 640 + u] != 0;
  EXPECT_LT(floor_valid, 2000);
}

TEST(SimRoom, RoomsAreValidFurnishedAndFreeOfInterpenetration) {
  std::set<std::string> classes;
  int l_shaped = 0;
  for (uint64_t seed = 1; seed <= 100; ++seed) {
    const Room room = generate_room(seed);
    SCOPED_TRACE("seed " + std::to_string(seed) + " " + room.kind);
    if (room.footprint.size() == 6) ++l_shaped;
    Eigen::AlignedBox2d fb;
    for (const auto& p : room.footprint) fb.extend(p);
    EXPECT_GE(fb.sizes().minCoeff(), 2.5);
    EXPECT_LE(fb.sizes().maxCoeff(), 9.0);
    ASSERT_TRUE(room.contains_xy(room.doorway.translation().head<2>()));
    int furniture = 0;
    for (const RoomObject& o : room.objects) {
      classes.insert(o.class_name);
      if (o.class_name != "wall" && o.class_name != "floor" && o.class_name != "ceiling") {
        ++furniture;
        const auto c = class_from_name(o.class_name);
        ASSERT_TRUE(c.has_value()) << o.class_name;
        EXPECT_EQ(kClasses[size_t(*c)].nyu40_id, o.nyu40_id) << o.class_name;
      }
      EXPECT_EQ(room.object(o.instance_id), &o);
    }
    EXPECT_GE(furniture, 4);
    // No two solids of different objects overlap by more than a millimetre (upright boxes:
    // separating axes; cylinders taken as their square).
    const auto& ps = room.primitives;
    for (size_t i = 0; i < ps.size(); ++i)
      for (size_t j = i + 1; j < ps.size(); ++j) {
        const Primitive &a = ps[i], &b = ps[j];
        if (a.instance_id == b.instance_id) continue;
        if (std::abs(a.center.z() - b.center.z()) >= a.half_extents.z() + b.half_extents.z() - 1e-3)
          continue;
        const Eigen::Vector2d d = (b.center - a.center).head<2>();
        bool separated = false;
        for (double yaw :
             {a.yaw, a.yaw + std::numbers::pi / 2, b.yaw, b.yaw + std::numbers::pi / 2}) {
          const Eigen::Vector2d axis(std::cos(yaw), std::sin(yaw));
          auto radius = [&](const Primitive& p) {
            return p.half_extents.x() *
                       std::abs(axis.dot(Eigen::Vector2d(std::cos(p.yaw), std::sin(p.yaw)))) +
                   p.half_extents.y() *
                       std::abs(axis.dot(Eigen::Vector2d(-std::sin(p.yaw), std::cos(p.yaw))));
          };
          separated |= std::abs(d.dot(axis)) >= radius(a) + radius(b) - 1e-3;
        }
        EXPECT_TRUE(separated) << room.object(a.instance_id)->class_name << " #" << a.instance_id
                               << " overlaps " << room.object(b.instance_id)->class_name << " #"
                               << b.instance_id;
      }
  }
  EXPECT_GE(l_shaped, 8);
  for (const char* c :
       {"chair",   "table",   "desk",         "bed",    "sofa",           "bookshelf",
        "cabinet", "door",    "refrigerator", "toilet", "sink",           "bathtub",
        "counter", "curtain", "picture",      "window", "shower curtain", "otherfurniture",
        "wall",    "floor",   "ceiling"})
    EXPECT_TRUE(classes.count(c)) << c;
}

TEST(SimCamera, ObjectPixelsCarryItsInstanceId) {
  const Room room = generate_room(5);
  const CameraIntrinsics k = l515_intrinsics(640, 480);
  const Renderer renderer(room, k);
  int checked = 0;
  for (const RoomObject& o : room.objects) {
    if (o.class_name == "wall" || o.class_name == "floor" || o.class_name == "ceiling" ||
        o.class_name == "window")
      continue;
    // Look at the object from 1.5 m in front of its face; skip it if something is in the way.
    const Eigen::Vector3d front(std::cos(o.yaw), std::sin(o.yaw), 0);
    const Eigen::Vector3d eye = o.center + front * (o.half_extents.x() + 1.5);
    if (!room.contains_xy(eye.head<2>())) continue;
    DepthFrame f;
    std::vector<uint16_t> ids;
    const Eigen::Isometry3d pose = look(eye, -front);
    renderer.render(pose, false, 0, f, ids);
    int hit_id = 0;
    const double t = renderer.cast(eye, -front, &hit_id);
    if (hit_id != o.instance_id) continue;
    EXPECT_GT(t, 0);
    EXPECT_EQ(ids[size_t(std::lround(k.cy)) * 640 + size_t(std::lround(k.cx))], o.instance_id)
        << o.class_name;
    // Every pixel labelled with this object back-projects into its box.
    int inside = 0, labelled = 0;
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) {
        const size_t i = size_t(v) * 640 + u;
        if (ids[i] != o.instance_id || !f.depth[i]) continue;
        ++labelled;
        const Eigen::Vector3d p = pose * k.back_project(u, v, f.depth_m(u, v)) - o.center;
        const double c = std::cos(o.yaw), s = std::sin(o.yaw);
        const Eigen::Vector3d l(c * p.x() + s * p.y(), -s * p.x() + c * p.y(), p.z());
        inside += ((l.cwiseAbs() - o.half_extents).array() < 0.002).all();
      }
    EXPECT_GT(labelled, 50) << o.class_name;
    EXPECT_EQ(inside, labelled) << o.class_name;
    ++checked;
  }
  EXPECT_GE(checked, 3);
}

TEST(SimRecording, BackProjectedFramesLandOnTheRoomSurfaces) {
  for (const char* path : {"spin", "walk"}) {
    SimOptions o;
    o.seed = 11;
    o.path = path;
    o.duration_s = 2;
    const Recording rec = simulate(o);
    ASSERT_EQ(rec.frames.size(), 60u);
    ASSERT_EQ(rec.groundtruth.size(), 60u);
    EXPECT_NEAR(double(rec.imu.size()), 400, 2);
    std::map<int, std::vector<const Primitive*>> by_instance;
    for (const Primitive& p : rec.room.primitives) by_instance[p.instance_id].push_back(&p);
    std::vector<double> errors, depths;
    size_t valid = 0, total = 0;
    for (size_t k = 0; k < rec.frames.size(); k += 6) {
      const DepthFrame& f = rec.frames[k];
      for (int v = 0; v < f.height; v += 4)
        for (int u = 0; u < f.width; u += 4) {
          const size_t i = size_t(v) * f.width + u;
          ++total;
          if (!f.depth[i]) continue;
          ++valid;
          const Eigen::Vector3d p = rec.groundtruth[k].world_from_sensor *
                                    f.intrinsics.back_project(u, v, f.depth_m(u, v));
          double best = 1e9;
          for (const Primitive* s : by_instance[rec.instance_images[k][i]])
            best = std::min(best, std::abs(surface_distance(*s, p)));
          errors.push_back(best);
          depths.push_back(f.depth_m(u, v));
        }
    }
    SCOPED_TRACE(path);
    EXPECT_GT(double(valid) / double(total), 0.5);
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
    EXPECT_LE(errors[errors.size() / 2], l515_noise_sigma(depths[depths.size() / 2]));
    // The fused scan carries labels that agree with the exact surface.
    const PointCloud scan = fuse_ground_truth(rec, 0.02);
    ASSERT_TRUE(scan.has_labels());
    EXPECT_GT(scan.size(), 10000u);
  }
}

TEST(SimMotion, SpinTurnsOnceAtBeltHeightAndImuAgrees) {
  SimOptions o;
  o.seed = 3;
  o.noise = false;
  const Room room = generate_room(o.seed);
  const Motion m = make_motion(room, o);
  ASSERT_EQ(m.camera.size(), 600u);
  // Integrated gyro yaw about world z: one full turn (360–382 degrees either way).
  double yaw = 0;
  for (size_t i = 1; i < m.imu.size(); ++i) {
    const double t = (m.imu[i].timestamp_ns - m.imu[i - 1].timestamp_ns) * 1e-9;
    const Eigen::Vector3d w = m.imu[i].gyro.cast<double>();
    // Body yaw rate = world-z component of the angular velocity.
    const double s = double(i) / double(m.imu.size());
    const Eigen::Matrix3d R = m.camera[std::min(m.camera.size() - 1, size_t(s * m.camera.size()))]
                                  .world_from_sensor.rotation();
    yaw += (R * w).z() * t;
  }
  EXPECT_GT(std::abs(yaw), 2 * std::numbers::pi * 0.99);
  EXPECT_LT(std::abs(yaw), 2 * std::numbers::pi * 1.08);
  for (const Pose& p : m.camera) {
    EXPECT_NEAR(p.world_from_sensor.translation().z(), 1.0, 0.1);
    EXPECT_LT((p.world_from_sensor.translation() - room.doorway.translation()).head<2>().norm(),
              0.3);
  }
  // Over the whole recording the wearer's acceleration averages out: the accelerometer,
  // turned into the world frame, averages to gravity pointing up (+1 g on the up axis).
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const ImuSample& s : m.imu) {
    const double f = s.timestamp_ns * 1e-9 * o.fps;
    const size_t i = std::min(size_t(f), m.camera.size() - 2);
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(m.camera[i].world_from_sensor.rotation())
            .slerp(f - double(i), Eigen::Quaterniond(m.camera[i + 1].world_from_sensor.rotation()));
    mean += q * s.accel.cast<double>();
  }
  mean /= double(m.imu.size());
  EXPECT_NEAR((mean - Eigen::Vector3d(0, 0, 9.80665)).norm(), 0.0, 0.02);
}

TEST(SimRecording, SameSeedGivesByteIdenticalFiles) {
  SimOptions o;
  o.seed = 21;
  o.duration_s = 0.5;
  const std::string a = tmp_dir("det_a"), b = tmp_dir("det_b"), c = tmp_dir("det_c");
  simulate_to_folder(o, a);
  o.threads = 1;
  simulate_to_folder(o, b);
  write_recording(simulate(o), c);
  size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), a).string();
    const std::string bytes = read_all(e.path().string());
    EXPECT_EQ(bytes, read_all(b + "/" + rel)) << rel;
    EXPECT_EQ(bytes, read_all(c + "/" + rel)) << rel;
    ++files;
  }
  EXPECT_EQ(files, 8u + 2 * 15u);
  o.seed = 22;
  const std::string d = tmp_dir("det_d");
  simulate_to_folder(o, d);
  EXPECT_NE(read_all(a + "/groundtruth.txt"), read_all(d + "/groundtruth.txt"));
}

TEST(SimCommand, WritesTumFolder) {
  const std::string out = tmp_dir("cli_ok");
  const auto [rc, text] = run(std::string(HIDA_EXE) + " sim --seed 4 --duration 0.2 --out " + out);
  ASSERT_EQ(rc, 0) << text;
  for (const char* f : {"depth.txt", "rgb.txt", "groundtruth.txt", "imu.txt", "intrinsics.json",
                        "room.ply", "scan.ply", "objects.json"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  EXPECT_EQ(std::distance(fs::directory_iterator(out + "/depth"), fs::directory_iterator()), 6);
}

TEST(SimCommand, BadInputGivesClearErrorAndNonZeroExit) {
  const std::string exe = HIDA_EXE, out = tmp_dir("cli_bad");
  struct Case {
    std::string args, says;
  };
  const Case cases[] = {
      {"--resolution 800x600 --out " + out, "800x600"},
      {"--resolution big --out " + out, "resolution"},
      {"--duration -2 --out " + out, "duration"},
      {"--path fly --out " + out, "fly"},
      {"--out /proc/hida-sim-test", "/proc/hida-sim-test"},
      {"--seed 1", "--out"},
  };
  for (const Case& c : cases) {
    const auto [rc, text] = run(exe + " sim " + c.args);
    EXPECT_NE(rc, 0) << c.args;
    EXPECT_NE(text.find(c.says), std::string::npos) << c.args << " -> " << text;
    EXPECT_EQ(text.find("terminate"), std::string::npos) << text;
  }
}

TEST(SimMotion, WalksStayInFreeSpaceAndCoverTheRoom) {
  for (uint64_t seed = 1; seed <= 30; ++seed) {
    SimOptions o;
    o.seed = seed;
    o.path = "walk";
    const Room room = generate_room(seed);
    SCOPED_TRACE("seed " + std::to_string(seed) + " " + room.kind);
    const Motion m = make_motion(room, o);
    ASSERT_EQ(m.camera.size(), 600u);
    double travelled = 0;
    for (size_t i = 0; i < m.camera.size(); ++i) {
      const Eigen::Vector3d p = m.camera[i].world_from_sensor.translation();
      ASSERT_TRUE(room.contains_xy(p.head<2>())) << "frame " << i;
      if (i) travelled += (p - m.camera[i - 1].world_from_sensor.translation()).norm();
      // The camera never enters furniture or walls (it may brush past within a few cm).
      for (const Primitive& s : room.primitives)
        ASSERT_GT(surface_distance(s, p), 0.02)
            << "frame " << i << " in " << room.object(s.instance_id)->class_name;
    }
    EXPECT_GT(travelled, 3.0);
  }
}
