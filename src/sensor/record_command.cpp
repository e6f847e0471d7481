// `hida record SOURCE --out DIR`: a live scan (or a recording) kept as a TUM folder, so that a
// scan that went wrong in the field can be replayed at the desk.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/sensor/sensor.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{"Record a camera (or copy a recording) into a TUM RGB-D folder for replay"};
  std::string uri = "live", out, resolution = "640x480";
  double seconds = 20;
  app.add_option("SOURCE", uri, "live|l515|d400, or a folder, .bag or .sens")
      ->capture_default_str();
  app.add_option("--out", out, "folder to write (depth/, rgb/, depth.txt, imu.txt, ...)")
      ->required();
  app.add_option("--seconds", seconds, "how long to record; 0: a whole recording")
      ->capture_default_str();
  app.add_option("--resolution", resolution, "live camera depth size: 1024x768, 640x480, 320x240")
      ->capture_default_str();
  HIDA_CLI_PARSE(app, argc, argv);

  hida::sensor::CameraOptions camera;
  if (std::sscanf(resolution.c_str(), "%dx%d", &camera.width, &camera.height) != 2 ||
      camera.width <= 0 || camera.height <= 0)
    hida::fail("--resolution: expected WIDTHxHEIGHT, got '%s'", resolution.c_str());
  const auto stats = hida::sensor::record_to_folder(uri, out, seconds, camera);
  std::printf("%s: %lld frames over %.2f s, %lld IMU samples, %lld dropped\n", out.c_str(),
              (long long)stats.frames, stats.seconds, (long long)stats.imu,
              (long long)stats.dropped);
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_command_record = {
    "record", "record a camera (or copy a recording) into a TUM folder for replay", &run};
