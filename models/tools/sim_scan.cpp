// sim_scan SEED OUT_DIR [DURATION_S] [--tracked] [--catalogue] [--walk]: training data for
// models/train.py, made without writing the frames (an L515 doorway spin, or with --walk a
// walk through the room, 640x480, noise on; --catalogue: Sweet Home 3D's furniture and clutter).
// sim_scan SEED --kind [--catalogue]: prints the kind of the seed's room (bathroom, kitchen, ...)
// and stops.
//
// Default: the labelled map that `hida sim` writes as scan.ply, fused with the ground-truth poses
// at 2 cm from the 6 Hz frames only (a fifth of the rendering). The range-noise draws use their
// own keys, so the points differ from `hida sim`'s in the noise only.
//
// --tracked: the map the daemon segments. Every 30 fps frame and the IMU go through HIDA's own
// tracker (hida::tracking, the daemon's defaults), the loop is closed, and Tracker::map() is
// written as scan.ply, moved into the ground truth's world by the first frame's two poses. Each
// map point takes the label of the nearest ground-truth map point within kLabelRadius; points
// with none (a tracking error, a return the ground-truth fusion dropped) stay unlabelled and
// are ignored by the losses.
// Built and run by scripts/make_training_data.sh (links hida::sim and hida::tracking).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <string>
#include <vector>

#include "hida/core/point_cloud.hpp"
#include "hida/core/voxel_hash.hpp"
#include "hida/sim/sim.hpp"
#include "hida/tracking/tracking.hpp"

namespace {

constexpr double kLabelRadius = 0.04;  // two map voxels: beyond this a point has no counterpart

// Labels of `map` from the nearest point of `truth` (same world frame) within kLabelRadius.
void transfer_labels(const hida::PointCloud& truth, hida::PointCloud& map) {
  std::vector<uint32_t> all(truth.size());
  std::iota(all.begin(), all.end(), 0u);
  hida::CellBuckets grid;  // cells of kLabelRadius: the nearest within it is in the 27 around
  grid.build(truth.xyz, all, float(kLabelRadius));
  const float inv = float(1.0 / kLabelRadius);
  map.semantic.assign(map.size(), 0);
  map.instance.assign(map.size(), 0);
  for (size_t i = 0; i < map.size(); ++i) {
    const hida::Cell c = hida::cell_of(map.xyz[i], inv);
    float best = float(kLabelRadius * kLabelRadius);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const int32_t id = grid.map.find(hida::cell_key(c.x + dx, c.y + dy, c.z + dz));
          if (id < 0) continue;
          for (uint32_t k = grid.start[size_t(id)]; k < grid.start[size_t(id) + 1]; ++k) {
            const uint32_t t = grid.points[k];
            const float d = (truth.xyz[t] - map.xyz[i]).squaredNorm();
            if (d >= best) continue;
            best = d;
            map.semantic[i] = truth.semantic[t];
            map.instance[i] = truth.instance[t];
          }
        }
  }
}

}  // namespace

int main(int argc, char** argv) {
  // Flags may come anywhere after the seed; the rest are positional.
  bool tracked = false, kind_only = false;
  hida::sim::SimOptions o;
  std::vector<const char*> args;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--tracked") == 0) tracked = true;
    else if (std::strcmp(argv[i], "--kind") == 0) kind_only = true;
    else if (std::strcmp(argv[i], "--catalogue") == 0)
      o.furniture = hida::sim::Furniture::catalogue;
    else if (std::strcmp(argv[i], "--walk") == 0) o.path = "walk";
    else args.push_back(argv[i]);
  }
  if (kind_only && !args.empty()) {
    std::printf(
        "%s\n",
        hida::sim::generate_room(std::strtoull(args[0], nullptr, 10), o.furniture).kind.c_str());
    return 0;
  }
  if (args.size() < 2) {
    std::fprintf(stderr,
                 "usage: sim_scan SEED OUT_DIR [DURATION_S] [--tracked] [--catalogue] [--walk] | "
                 "sim_scan SEED --kind [--catalogue]\n");
    return 2;
  }
  try {
    o.seed = std::strtoull(args[0], nullptr, 10);
    if (args.size() > 2) o.duration_s = std::atof(args[2]);
    hida::sim::validate(o);
    hida::sim::Recording rec;
    rec.room = hida::sim::generate_room(o.seed, o.furniture);
    rec.intrinsics = hida::sim::l515_intrinsics(o.width, o.height);
    const hida::sim::Motion motion = hida::sim::make_motion(rec.room, o);
    const hida::sim::Renderer renderer(rec.room, rec.intrinsics);
    const size_t fuse_stride =
        size_t(std::max(1L, std::lround(o.fps / 6)));  // fuse_ground_truth's rate
    const size_t stride = tracked ? 1 : fuse_stride;
    hida::tracking::Tracker tracker;
    size_t imu_next = 0;
    std::vector<hida::ImuSample> imu;
    hida::DepthFrame frame;
    std::vector<uint16_t> instance;
    for (size_t k = 0; k < motion.camera.size(); k += stride) {
      renderer.render(motion.camera[k].world_from_sensor, o.noise, o.seed * 1000003ULL + k, frame,
                      instance);
      frame.timestamp_ns =
          std::llround(motion.camera[k].timestamp * 1e6) * 1000;  // hida sim's frame clock
      frame.sequence = k;
      if (tracked) {
        imu.clear();
        for (; imu_next < motion.imu.size() &&
               motion.imu[imu_next].timestamp_ns <= frame.timestamp_ns;
             ++imu_next)
          imu.push_back(motion.imu[imu_next]);
        tracker.track(frame, imu);
      }
      if (k % fuse_stride) continue;
      rec.frames.push_back(frame);
      rec.instance_images.push_back(instance);
      rec.groundtruth.push_back(motion.camera[k]);
    }
    rec.options = o;
    rec.options.fps = o.fps / double(fuse_stride);  // every kept frame is fused
    hida::PointCloud scan = hida::sim::fuse_ground_truth(rec, 0.02);
    if (tracked) {
      tracker.close_loop();
      hida::PointCloud map = tracker.map();
      // The tracker's world is fixed only once it has adopted gravity, so the first frame's pose
      // is taken from the final trajectory.
      const Eigen::Isometry3f truth_from_tracker =
          (motion.camera[0].world_from_sensor *
           tracker.trajectory().front().world_from_sensor.inverse())
              .cast<float>();
      for (size_t i = 0; i < map.size(); ++i) {
        map.xyz[i] = truth_from_tracker * map.xyz[i];
        map.normals[i] = truth_from_tracker.linear() * map.normals[i];
      }
      transfer_labels(scan, map);
      scan = std::move(map);
    }
    std::filesystem::create_directories(args[1]);
    // write_ply writes atomically (write_file_atomically), so models/train.py, which picks up
    // new rooms while it trains, never reads a half-written map.
    hida::write_ply(std::string(args[1]) + "/scan.ply", scan);
    std::printf("seed %s: %s, %zu frames %s, %zu points\n", args[0], rec.room.kind.c_str(),
                tracked ? motion.camera.size() : rec.frames.size(), tracked ? "tracked" : "fused",
                scan.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sim_scan: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
