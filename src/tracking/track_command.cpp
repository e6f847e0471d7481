// `hida track SOURCE --out trajectory.txt [--map map.ply]`: runs the tracker over a recording
// (or a live camera, bounded by --frames) and writes the TUM trajectory
// and the fused map. With --json, stdout is one JSON object of the same figures, for scripts, and
// the text goes to stderr.
#include <chrono>
#include <cstdio>
#include <CLI/CLI.hpp>

#include "hida/core/cli.hpp"
#include "hida/config/config.hpp"
#include "hida/core/error.hpp"
#include "hida/core/json_text.hpp"
#include "hida/core/log.hpp"
#include "hida/core/point_cloud.hpp"
#include "hida/core/pose.hpp"
#include "hida/sensor/sensor.hpp"
#include "hida/tracking/tracking.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{"Track a depth recording or camera: TUM trajectory and fused voxel map"};
  std::string source, out, map_path, config_path, groundtruth;
  int64_t max_frames = -1;
  bool no_imu = false, verbose = false, json = false;
  app.add_option("source", source, "TUM / sim / ICL folder, .bag, .sens, or live")->required();
  app.add_option("--out", out, "trajectory file (TUM format)")->required();
  app.add_option("--map", map_path, "fused map (PLY with normals and colour)");
  app.add_option("--config", config_path, "hida.yaml (its tracking section)");
  app.add_option("--frames", max_frames, "stop after this many frames");
  app.add_option("--groundtruth", groundtruth, "TUM trajectory to report ATE / RPE against");
  app.add_flag("--no-imu", no_imu, "ignore the source's IMU (constant-velocity prior)");
  app.add_flag("-v,--verbose", verbose, "log every frame's tracking quality");
  app.add_flag("--json", json, "print one JSON object on stdout (the text goes to stderr)");
  HIDA_CLI_PARSE(app, argc, argv);
  if (verbose) hida::log::set_level(hida::log::Level::debug);

  const hida::Config config = config_path.empty() ? hida::Config{} : hida::load_config(config_path);
  hida::tracking::Tracker tracker(config.tracking);
  auto src = hida::sensor::open_source(source);
  const hida::sensor::SourceInfo info = src->info();

  hida::DepthFrame frame;
  std::vector<hida::ImuSample> imu;
  int64_t frames = 0, lost = 0;
  double seconds = 0;
  {  // the progress line is erased before the results are printed
    hida::cli::Progress progress("hida track", max_frames >= 0 ? max_frames : info.frame_count,
                                 "frames");
    for (; max_frames < 0 || frames < max_frames;) {
      imu.clear();
      const auto status = src->read(frame, imu, std::chrono::milliseconds(2000));
      if (status == hida::sensor::ReadStatus::end) break;
      if (status == hida::sensor::ReadStatus::timeout) continue;
      if (status == hida::sensor::ReadStatus::fault)
        hida::fail("%s: %s", source.c_str(), src->last_fault().c_str());
      const auto t0 = std::chrono::steady_clock::now();
      tracker.track(frame, no_imu ? std::span<const hida::ImuSample>()
                                  : std::span<const hida::ImuSample>(imu));
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      ++frames;
      lost += tracker.quality().lost;
      progress.advance();
    }
  }
  if (frames == 0) hida::fail("%s: no frames", source.c_str());
  tracker.close_loop();
  const std::vector<hida::Pose> trajectory = tracker.trajectory();
  hida::write_tum_trajectory(out, trajectory);
  const hida::tracking::Coverage coverage = tracker.coverage();
  std::FILE* const text = json ? stderr : stdout;
  const double fps = double(frames) / seconds;
  std::fprintf(
      text,
      "%s (%s): %lld frames, %.1f fps tracking, %lld lost, %d keyframes, %d loop closures, "
      "coverage %d/12%s\n",
      source.c_str(), info.kind.c_str(), (long long)frames, fps, (long long)lost,
      tracker.keyframe_count(), tracker.loop_closures(), coverage.count(),
      tracker.gravity_aligned() ? ", gravity-aligned" : "");
  nlohmann::json j = {{"source", source},
                      {"kind", info.kind},
                      {"frames", frames},
                      {"fps", fps},
                      {"lost_frames", lost},
                      {"keyframes", tracker.keyframe_count()},
                      {"loop_closures", tracker.loop_closures()},
                      {"coverage_sectors", coverage.count()},  // of 12
                      {"gravity_aligned", tracker.gravity_aligned()},
                      {"trajectory", out}};
  if (!map_path.empty()) {
    const hida::PointCloud map = tracker.map();
    hida::write_ply(map_path, map);
    std::fprintf(text, "map: %zu points -> %s\n", map.size(), map_path.c_str());
    j["map"] = {{"path", map_path}, {"points", map.size()}};
  }
  if (!groundtruth.empty()) {
    const auto e =
        hida::tracking::evaluate_trajectory(trajectory, hida::read_tum_trajectory(groundtruth));
    std::fprintf(
        text,
        "vs %s: %d poses, ATE %.4f m, RPE %.4f m / %.3f deg per frame, final yaw error %.3f deg\n",
        groundtruth.c_str(), e.pairs, e.ate_rmse_m, e.rpe_trans_m, e.rpe_rot_deg,
        e.final_yaw_error_deg);
    j["groundtruth"] = {{"path", groundtruth},      {"poses", e.pairs},
                        {"ate_m", e.ate_rmse_m},    {"rpe_m", e.rpe_trans_m},  // per frame
                        {"rpe_deg", e.rpe_rot_deg}, {"final_yaw_error_deg", e.final_yaw_error_deg}};
  }
  if (json) std::printf("%s\n", hida::json_text(j).c_str());
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_command_track;
const hida::cli::Command hida_command_track = {"track",
                                               "track a recording: trajectory and fused map", &run};
