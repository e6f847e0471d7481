// `hida sim`: writes a simulated L515 recording of a procedural room as a TUM RGB-D folder.
#include <chrono>
#include <cstdio>

#include <CLI/CLI.hpp>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/sim/sim.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{
      "Simulate an Intel RealSense L515 scanning a procedurally furnished room.\n"
      "Writes DIR/{depth/*.png, rgb/*.png, depth.txt, rgb.txt, groundtruth.txt, imu.txt,\n"
      "intrinsics.json, room.ply, scan.ply, objects.json}.",
      "hida sim"};
  hida::sim::SimOptions o;
  std::string out, resolution = "640x480";
  app.add_option("--seed", o.seed, "room and motion seed (same seed, same bytes)");
  app.add_option("--out", out, "output folder (created)")->required();
  app.add_option("--path", o.path,
                 "spin: turn 360 degrees at the doorway; walk: walk through the room");
  app.add_option("--resolution", resolution, "640x480 or 1024x768");
  app.add_option("--duration", o.duration_s, "seconds of recording");
  app.add_option("--threads", o.threads, "worker threads (0 = one per core)");
  std::string furniture = "procedural";
  app.add_option(
         "--furniture", furniture,
         "procedural: boxes and cylinders; catalogue: Sweet Home 3D's CAD models with clutter "
         "(Debian's sweethome3d, sweethome3d-furniture)")
      ->capture_default_str();
  bool no_noise = false;
  app.add_flag("--no-noise", no_noise, "exact depth and IMU: no L515 faults, no noise");
  HIDA_CLI_PARSE(app, argc, argv);
  o.noise = !no_noise;
  if (furniture == "catalogue") o.furniture = hida::sim::Furniture::catalogue;
  else if (furniture != "procedural")
    hida::fail("--furniture: expected procedural or catalogue, got '%s'", furniture.c_str());
  int w = 0, h = 0;
  char tail = 0;
  if (std::sscanf(resolution.c_str(), "%dx%d%c", &w, &h, &tail) != 2)
    hida::fail("--resolution: expected WIDTHxHEIGHT (640x480 or 1024x768), got '%s'",
               resolution.c_str());
  o.width = w;
  o.height = h;
  hida::sim::validate(o);

  const auto t0 = std::chrono::steady_clock::now();
  const int frames = int(o.duration_s * o.fps + 1e-9);
  {
    hida::cli::Progress progress("hida sim", frames, "frames");
    hida::sim::simulate_to_folder(o, out, [&] { progress.advance(); });
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const hida::sim::Room room = hida::sim::generate_room(o.seed, o.furniture);
  const Eigen::AlignedBox3d b = room.bounds();
  std::printf(
      "hida sim: %s, %zu objects, %.1f x %.1f m, %s path: %d frames %dx%d in %.1f s -> %s\n",
      room.kind.c_str(), room.objects.size(), b.sizes().x(), b.sizes().y(), o.path.c_str(), frames,
      w, h, s, out.c_str());
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_command_sim;
const hida::cli::Command hida_command_sim = {
    "sim", "simulate an L515 scanning a furnished room (TUM folder)", &run};
