// sim_scan SEED OUT_DIR [DURATION_S]: the labelled fused map that `hida sim` writes as scan.ply
// (an L515 doorway spin, 640x480, noise on, fused with the ground-truth poses at 2 cm), made
// without writing the frames and rendering only the frames the fusion uses (6 Hz of the 30 fps
// motion): training data for models/train.py at a fifth of the CPU. The range-noise draws use
// their own keys, so the points differ from `hida sim`'s in the noise only.
// Built and run by scripts/make_training_data.sh (links hida::sim from a build tree).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "hida/core/point_cloud.hpp"
#include "hida/sim/sim.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: sim_scan SEED OUT_DIR [DURATION_S]\n");
    return 2;
  }
  try {
    hida::sim::SimOptions o;
    o.seed = std::strtoull(argv[1], nullptr, 10);
    if (argc > 3) o.duration_s = std::atof(argv[3]);
    hida::sim::validate(o);
    hida::sim::Recording rec;
    rec.room = hida::sim::generate_room(o.seed);
    rec.intrinsics = hida::sim::l515_intrinsics(o.width, o.height);
    const hida::sim::Motion motion = hida::sim::make_motion(rec.room, o);
    const hida::sim::Renderer renderer(rec.room, rec.intrinsics);
    const size_t stride = size_t(std::max(1L, std::lround(o.fps / 6)));  // fuse_ground_truth's rate
    for (size_t k = 0; k < motion.camera.size(); k += stride) {
      rec.frames.emplace_back();
      rec.instance_images.emplace_back();
      rec.groundtruth.push_back(motion.camera[k]);
      renderer.render(motion.camera[k].world_from_sensor, o.noise, o.seed * 1000003ULL + k,
                      rec.frames.back(), rec.instance_images.back());
    }
    rec.options = o;
    rec.options.fps = o.fps / double(stride);  // every kept frame is fused
    const hida::PointCloud scan = hida::sim::fuse_ground_truth(rec, 0.02);
    std::filesystem::create_directories(argv[2]);
    hida::write_ply(std::string(argv[2]) + "/scan.ply", scan);
    std::printf("seed %s: %s, %zu frames fused, %zu points\n", argv[1], rec.room.kind.c_str(),
                rec.frames.size(), scan.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sim_scan: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
