// `hida devices`: the connected RealSense cameras, as rs-enumerate-devices lists them: model,
// serial, firmware, USB speed and the nodes HIDA streams from. With none connected it says so and exits 0.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "sensor/v4l2.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{
      "List the connected RealSense cameras (model, serial, firmware, USB speed, video and IMU "
      "nodes)"};
  HIDA_CLI_PARSE(app, argc, argv);
  const auto cameras = hida::sensor::find_cameras(hida::sensor::real_sys());
  if (cameras.empty()) {
    std::printf(
        "no RealSense camera connected (no Intel L5xx/D4xx video node with a depth format)\n");
    return 0;
  }
  for (const auto& c : cameras) {
    auto or_none = [](const std::string& s) { return s.empty() ? "none" : s.c_str(); };
    const bool usb2 = c.usb_speed == "480";
    std::printf("%s (USB id 8086:%04x) serial %s, USB %s Mb/s%s at %s\n",
                hida::sensor::camera_model(c.pid), c.pid, or_none(c.serial), or_none(c.usb_speed),
                usb2 ? " (USB 2: too slow for depth and colour)" : "", c.usb.c_str());
    std::string metadata;
    for (const std::string& m : c.metadata) metadata += (metadata.empty() ? "" : " ") + m;
    std::printf("  depth %s, infrared %s, metadata %s, accelerometer %s, gyro %s\n",
                c.depth.c_str(), or_none(c.ir), or_none(metadata), or_none(c.accel),
                or_none(c.gyro));
    std::string firmware;
    try {
      firmware = hida::sensor::camera_firmware(hida::sensor::real_sys(), c);
    } catch (const hida::Error& e) { firmware = std::string("unknown (") + e.what() + ")"; }
    std::printf("  firmware %s\n", firmware.c_str());
  }
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_command_devices;
const hida::cli::Command hida_command_devices = {"devices", "list the connected RealSense cameras",
                                                 &run};
