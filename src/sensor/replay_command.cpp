// `hida replay SOURCE`: what a recording (or camera) holds, then plays it through a FrameRing
// exactly as the daemon would, in real time or as fast as possible. With --json, stdout is one
// JSON object of the same figures, for scripts, and the text goes to stderr.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <optional>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/core/json_text.hpp"
#include "hida/sensor/sensor.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{
      "Replay a recording (TUM/sim folder, .bag, .sens) or a camera and print what it holds"};
  std::string uri;
  bool realtime = false, json = false;
  int64_t max_frames = -1;
  app.add_option("SOURCE", uri, "folder, .bag, .sens, or live|l515|d400")->required();
  app.add_flag("--realtime", realtime, "pace frames at the recorded rate");
  app.add_option("--frames", max_frames, "stop after N frames");
  app.add_flag("--json", json, "print one JSON object on stdout (the text goes to stderr)");
  std::string resolution = "640x480";
  app.add_option("--resolution", resolution,
                 "live camera depth size: 1024x768, 640x480 or 320x240");
  HIDA_CLI_PARSE(app, argc, argv);

  using namespace hida::sensor;
  CameraOptions camera;
  if (std::sscanf(resolution.c_str(), "%dx%d", &camera.width, &camera.height) != 2 ||
      camera.width <= 0 || camera.height <= 0)
    hida::fail("--resolution: expected WIDTHxHEIGHT, got '%s'", resolution.c_str());
  auto source = open_source(uri, realtime, camera);
  const SourceInfo info = source->info();
  const auto& k = info.intrinsics;
  std::FILE* const text = json ? stderr : stdout;
  std::fprintf(text, "source:      %s\nkind:        %s\n", uri.c_str(), info.kind.c_str());
  for (const auto& s : info.streams) std::fprintf(text, "stream:      %s\n", s.c_str());
  if (info.frame_count >= 0) std::fprintf(text, "frames:      %lld\n", (long long)info.frame_count);
  else std::fprintf(text, "frames:      live\n");
  std::fprintf(text, "fps:         %.3f\n", info.fps);
  std::fprintf(text, "intrinsics:  %dx%d fx %.3f fy %.3f cx %.3f cy %.3f distortion %s", k.width,
               k.height, k.fx, k.fy, k.cx, k.cy, hida::to_string(k.distortion));
  if (k.distortion != hida::CameraIntrinsics::Distortion::none)
    std::fprintf(text, " [%g %g %g %g %g]", k.coeffs[0], k.coeffs[1], k.coeffs[2], k.coeffs[3],
                 k.coeffs[4]);
  std::fprintf(text, "\ndepth unit:  %.6g m\n", info.depth_unit);
  std::fprintf(text, "duration:    %.3f s\nrgb:         %s\nimu:         %s\n", info.duration_s,
               info.has_rgb ? "yes" : "no", info.has_imu ? "yes" : "no");
  std::fflush(text);

  // Play through a ring as the daemon does; the consumer is this thread.
  SensorThreadOptions options;
  options.width = k.width;
  options.height = k.height;
  std::optional<UsbWatch> usb;  // a live camera: reconnect on hot-plug, reset when stalled
  if (is_camera_uri(uri)) options.devices = &usb.emplace();
  bool opened = false;
  SensorThread thread(
      [&]() -> std::unique_ptr<FrameSource> {
        if (opened) return open_source(uri, realtime, camera);  // reconnect after a live fault
        opened = true;
        return std::move(source);
      },
      options);
  thread.start();
  hida::DepthFrame frame;
  std::vector<hida::ImuSample> imu;
  int64_t frames = 0, imu_count = 0, first_ns = 0, last_ns = 0;
  double valid_share = 0;
  const auto t0 = std::chrono::steady_clock::now();
  std::string unreadable;  // why the recording could not be read to its end, if it could not
  while (max_frames < 0 || frames < max_frames) {
    const ReadStatus s = thread.ring().pop(frame, imu, std::chrono::milliseconds(500));
    while (auto e = thread.next_event(std::chrono::milliseconds(0))) {
      if (e->kind == SensorEvent::Kind::end) continue;
      std::fprintf(stderr, "event: %s (%s)\n", e->message.c_str(), e->detail.c_str());
      if (e->message == kRecordingUnreadable) unreadable = e->detail;
    }
    if (s == ReadStatus::end) break;
    if (s != ReadStatus::frame) continue;
    if (frames == 0) first_ns = frame.timestamp_ns;
    last_ns = frame.timestamp_ns;
    size_t valid = 0;
    for (uint16_t d : frame.depth) valid += d != 0;
    valid_share += frame.depth.empty() ? 0 : double(valid) / double(frame.depth.size());
    imu_count += int64_t(imu.size());
    imu.clear();
    ++frames;
  }
  thread.stop();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto st = thread.ring().stats();
  const double played_s = (last_ns - first_ns) * 1e-9, played_fps = wall > 0 ? frames / wall : 0.0;
  const double valid_percent = frames ? 100.0 * valid_share / double(frames) : 0.0;
  std::fprintf(
      text,
      "played:      %lld frames, %lld imu samples, %.3f s of recording in %.3f s wall (%.1f frames/s)\n",
      (long long)frames, (long long)imu_count, played_s, wall, played_fps);
  std::fprintf(text, "valid depth: %.1f %% of pixels (mean over frames)\n", valid_percent);
  std::fprintf(text, "ring:        %llu published, %llu delivered, %llu dropped\n",
               (unsigned long long)st.published, (unsigned long long)st.popped,
               (unsigned long long)st.dropped);
  // The frames played are printed, but a recording cut short is a failure for scripts.
  while (auto e = thread.next_event(std::chrono::milliseconds(0)))
    if (e->message == kRecordingUnreadable) unreadable = e->detail;
  if (json) {
    nlohmann::json j = {
        {"source", uri},
        {"kind", info.kind},
        {"streams", info.streams},
        {"frames", info.frame_count >= 0 ? nlohmann::json(info.frame_count) : nullptr},  // live
        {"fps", info.fps},
        {"intrinsics",
         {{"width", k.width},
          {"height", k.height},
          {"fx", k.fx},
          {"fy", k.fy},
          {"cx", k.cx},
          {"cy", k.cy},
          {"distortion", hida::to_string(k.distortion)},
          {"coeffs", k.coeffs}}},
        {"depth_unit_m", info.depth_unit},
        {"duration_s", info.duration_s},
        {"rgb", info.has_rgb},
        {"imu", info.has_imu},
        {"played_frames", frames},
        {"played_imu_samples", imu_count},
        {"played_s", played_s},
        {"wall_s", wall},
        {"played_fps", played_fps},
        {"valid_depth_percent", valid_percent},
        {"ring", {{"published", st.published}, {"delivered", st.popped}, {"dropped", st.dropped}}}};
    if (!unreadable.empty()) j["unreadable"] = unreadable;
    std::printf("%s\n", hida::json_text(j).c_str());
  }
  if (!unreadable.empty()) hida::fail("recording unreadable: %s", unreadable.c_str());
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_command_replay;
const hida::cli::Command hida_command_replay = {"replay", "print and play a recording or camera",
                                                &run};
