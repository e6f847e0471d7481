// `hida bench sim`: how long the simulator takes for the scan the product records (20 s at
// 30 fps), per stage, at both L515 resolutions.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include <CLI/CLI.hpp>

#include "hida/core/cli.hpp"
#include "hida/sim/sim.hpp"

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int run(int argc, char** argv) {
  CLI::App app{"Time the simulator: room generation, rendering, and a whole `hida sim` run.",
               "hida bench sim"};
  double duration = 20;
  uint64_t seed = 1;
  int threads = 0;
  std::string scratch = (std::filesystem::temp_directory_path() / "hida-bench-sim").string();
  app.add_option("--duration", duration, "seconds of recording per run");
  app.add_option("--seed", seed, "room seed");
  app.add_option("--threads", threads, "worker threads (0 = one per core)");
  app.add_option("--scratch", scratch, "folder the runs write to (removed afterwards)");
  HIDA_CLI_PARSE(app, argc, argv);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress shows as it happens, even into a file
  const int cores = threads > 0 ? threads : int(std::thread::hardware_concurrency());
  std::printf("hida bench sim: seed %llu, %.0f s at 30 fps, %d threads\n", (unsigned long long)seed,
              duration, cores);

  auto t0 = std::chrono::steady_clock::now();
  const hida::sim::Room room = hida::sim::generate_room(seed);
  std::printf("  room generation       %8.3f s  (%s, %zu primitives, %zu objects)\n",
              seconds_since(t0), room.kind.c_str(), room.primitives.size(), room.objects.size());

  double sim640 = 0;
  for (const auto& [w, h] : {std::pair{640, 480}, std::pair{1024, 768}}) {
    hida::sim::SimOptions o;
    o.seed = seed;
    o.width = w;
    o.height = h;
    o.duration_s = duration;
    o.threads = threads;
    // Rendering alone (one frame in ten, scaled), then the whole command: render, encode PNGs,
    // fuse the scan, write the room files.
    const hida::CameraIntrinsics k = hida::sim::l515_intrinsics(w, h);
    const hida::sim::Motion motion = hida::sim::make_motion(room, o);
    const hida::sim::Renderer renderer(room, k);
    hida::DepthFrame f;
    std::vector<uint16_t> ids;
    t0 = std::chrono::steady_clock::now();
    int rendered = 0;
    for (size_t i = 0; i < motion.camera.size(); i += 10, ++rendered)
      renderer.render(motion.camera[i].world_from_sensor, true, i, f, ids);
    const double per_frame = seconds_since(t0) / rendered;
    const double mrays = double(w) * h / per_frame / 1e6;
    std::printf("  render %4dx%-4d       %8.1f ms/frame on one thread (%.1f Mrays/s)\n", w, h,
                per_frame * 1e3, mrays);

    std::filesystem::remove_all(scratch);
    t0 = std::chrono::steady_clock::now();
    hida::sim::simulate_to_folder(o, scratch);
    const double total = seconds_since(t0);
    std::uintmax_t bytes = 0;
    for (const auto& e : std::filesystem::recursive_directory_iterator(scratch))
      if (e.is_regular_file()) bytes += e.file_size();
    std::filesystem::remove_all(scratch);
    std::printf(
        "  hida sim %4dx%-4d     %8.2f s for %zu frames (%.1f fps, %.0f MB written; render share %.0f %%)\n",
        w, h, total, motion.camera.size(), motion.camera.size() / total, bytes / 1e6,
        100.0 * per_frame * motion.camera.size() / cores / total);
    if (w == 640) sim640 = total * 20.0 / duration;
  }
  std::printf("goal sim_640_20s: %.2f s (target <= 60) %s\n", sim640,
              sim640 <= 60 ? "ok" : "short");
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_bench_sim;
const hida::cli::Command hida_bench_sim = {
    "sim", "simulator: 20 s of L515 frames at 640x480 and 1024x768", &run};
