// `hida bench track`: speed at 640x480 on one core, map memory for a 20 s scan, accuracy on
// simulated spins and walks and on the shared real frames, and the same frames side by side
// with Open3D's RGB-D odometry (scripts/bench_track_open3d.py, run in this process's lifetime).
#include <algorithm>
#include <chrono>
#include <ctime>
#include <unistd.h>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/sensor/sensor.hpp"
#include "hida/sim/sim.hpp"
#include "hida/tracking/tracking.hpp"

namespace fs = std::filesystem;
using namespace hida;
using namespace hida::tracking;

namespace {

struct Result {
  std::vector<Pose> trajectory;
  int frames = 0, lost = 0, keyframes = 0, loops = 0;
  double track_s = 0;  // wall time inside track() only
  double cpu_s = 0;    // this thread's CPU time inside track() (what a loaded machine cannot steal)
  size_t memory = 0, map_points = 0;
  double seconds_per_frame() const { return frames ? track_s / frames : 0; }
  double cpu_seconds_per_frame() const { return frames ? cpu_s / frames : 0; }
};

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// One frame through the tracker, its wall and thread CPU time and its loss counted in `r`.
void track_timed(Tracker& tracker, const DepthFrame& frame, const std::vector<ImuSample>& imu,
                 bool with_imu, Result& r) {
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = thread_cpu_s();
  tracker.track(frame, with_imu ? std::span<const ImuSample>(imu) : std::span<const ImuSample>());
  r.cpu_s += thread_cpu_s() - c0;
  r.track_s += since(t0);
  ++r.frames;
  r.lost += tracker.quality().lost;
}

Result track_recording(const sim::Recording& rec, bool with_imu, size_t max_frames = SIZE_MAX) {
  Result r;
  Tracker tracker;
  size_t next_imu = 0;
  std::vector<ImuSample> imu;
  for (size_t i = 0; i < rec.frames.size() && i < max_frames; ++i) {
    imu.clear();
    while (next_imu < rec.imu.size() &&
           rec.imu[next_imu].timestamp_ns <= rec.frames[i].timestamp_ns)
      imu.push_back(rec.imu[next_imu++]);
    track_timed(tracker, rec.frames[i], imu, with_imu, r);
  }
  tracker.close_loop();
  r.trajectory = tracker.trajectory();
  r.keyframes = tracker.keyframe_count();
  r.loops = tracker.loop_closures();
  r.map_points = tracker.map().size();
  r.memory = tracker.memory_bytes();
  return r;
}

Result track_source(const std::string& uri, bool with_imu, int max_frames) {
  Result r;
  Tracker tracker;
  auto src = sensor::open_source(uri);
  DepthFrame f;
  std::vector<ImuSample> imu;
  while (max_frames < 0 || r.frames < max_frames) {
    imu.clear();
    if (src->read(f, imu, std::chrono::milliseconds(2000)) != sensor::ReadStatus::frame) break;
    track_timed(tracker, f, imu, with_imu, r);
  }
  tracker.close_loop();
  r.trajectory = tracker.trajectory();
  r.keyframes = tracker.keyframe_count();
  return r;
}

// Redwood .log ground truth (per frame "k k k+1" + 4x4 camera-to-world), stamped k / 30 s like
// the sensor's Redwood source.
std::vector<Pose> read_redwood_log(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail("%s: cannot open", path.c_str());
  std::vector<Pose> out;
  int a, b, c;
  while (in >> a >> b >> c) {
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) in >> M(r, k);
    Pose p;
    p.timestamp = double(out.size()) / 30.0;
    p.world_from_sensor = Eigen::Isometry3d(M);
    out.push_back(p);
  }
  return out;
}

struct Peer {
  bool ran = false;
  std::string why;  // when it did not run
  std::vector<Pose> trajectory;
  double seconds_per_pair = 0;
  int failed = 0;
};

Peer run_open3d(const std::string& folder, const CameraIntrinsics& k, double depth_scale,
                int frames, const std::string& out) {
  Peer p;
  const std::string script = std::string(HIDA_SOURCE_DIR) + "/scripts/bench_track_open3d.py";
  const std::string cmd = strprintf(
      "OMP_NUM_THREADS=1 /usr/bin/python3 '%s' '%s' --fx %.6f --fy %.6f --cx %.6f --cy %.6f "
      "--depth-scale %.3f --frames %d --out '%s' 2>&1",
      script.c_str(), folder.c_str(), k.fx, k.fy, k.cx, k.cy, depth_scale, frames, out.c_str());
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  if (!pipe) return p.why = "cannot start python3", p;
  std::string text;
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof buf, pipe.get())) text.append(buf, n);
  const int status = pclose(pipe.release());
  const size_t brace = text.rfind('{');
  if (status != 0 || brace == std::string::npos)
    return p.why = "script failed: " + text.substr(0, 300), p;
  const auto j = nlohmann::json::parse(text.substr(brace), nullptr, false);
  if (j.is_discarded()) return p.why = "unreadable output: " + text.substr(0, 300), p;
  p.seconds_per_pair = j.value("seconds_per_pair", 0.0);
  p.failed = j.value("failed", 0);
  p.trajectory = read_tum_trajectory(out);
  p.ran = true;
  return p;
}

const char* verdict(bool ok) { return ok ? "ok" : "short"; }

int run(int argc, char** argv) {
  CLI::App app{
      "Tracking benchmark: speed, memory, accuracy, and Open3D RGB-D odometry as the peer"};
  // The tracker's parameters were tuned on the spins and walks of seeds 1-3 and 201-230: accuracy
  // counts only on seeds no tuning saw, from 101 on.
  int spins = 20, walks = 10, first_seed = 101, peer_frames = 40;
  bool quick = false;
  app.add_option("--spins", spins, "simulated spins at 640x480")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--walks", walks, "simulated walks at 640x480")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--first-seed", first_seed,
                 "the first simulated room (1-3 and 201-230: the tuning seeds)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--peer-frames", peer_frames,
                 "frames of the simulated spin given to both trackers")
      ->check(CLI::Range(2, 600));
  app.add_flag("--quick", quick, "one spin and one walk, no 1024x768 run, 10 peer frames");
  HIDA_CLI_PARSE(app, argc, argv);
  if (quick) spins = walks = 1, peer_frames = 10;
  const std::string shared = HIDA_SHARED_DIR;
  const fs::path tmp = fs::temp_directory_path() / strprintf("hida-bench-track-%d", int(getpid()));
  fs::create_directories(tmp);

  const int last_seed = first_seed + std::max(spins, walks) - 1;
  auto tuned_on = [](int seed) { return seed <= 3 || (seed >= 201 && seed <= 230); };
  bool held_out = true;
  for (int seed = first_seed; seed <= last_seed; ++seed) held_out = held_out && !tuned_on(seed);
  std::printf("hida bench track (single thread; sim: 20 s, 30 Hz, noise on; seeds %d..%d%s)\n\n",
              first_seed, last_seed,
              held_out ? ", held out from tuning (seeds 1-3 and 201-230)"
                       : ", INCLUDING TUNING SEEDS (1-3 and 201-230)");
  double fps = 0, cpu_fps = 0, worst_yaw = 0;
  std::vector<double> spin_ate, walk_ate;  // 640x480
  int lost_frames = 0, loop_closures = 0;
  sim::Recording first_spin;
  std::printf("%-26s %6s %5s %4s %4s %9s %9s %9s %9s %7s %7s\n", "sequence", "frames", "lost", "kf",
              "loop", "ATE m", "RPE m", "RPE deg", "yaw deg", "ms/fr", "cpu ms");
  auto report = [&](const std::string& name, const Result& r, const std::vector<Pose>& gt) {
    const TrajectoryError e = evaluate_trajectory(r.trajectory, gt);
    std::printf("%-26s %6d %5d %4d %4d %9.4f %9.4f %9.3f %9.3f %7.2f %7.2f\n", name.c_str(),
                r.frames, r.lost, r.keyframes, r.loops, e.ate_rmse_m, e.rpe_trans_m, e.rpe_rot_deg,
                e.final_yaw_error_deg, 1e3 * r.seconds_per_frame(),
                1e3 * r.cpu_seconds_per_frame());
    std::fflush(stdout);
    return e;
  };
  struct Setting {
    const char* path;
    int width, height, count;
  };
  std::vector<Setting> settings = {{"spin", 640, 480, spins}, {"walk", 640, 480, walks}};
  if (!quick) settings.push_back({"spin", 1024, 768, 1});
  for (const Setting& s : settings)
    for (int seed = first_seed; seed < first_seed + s.count; ++seed) {
      sim::SimOptions o;
      o.seed = uint64_t(seed);
      o.path = s.path;
      o.width = s.width, o.height = s.height;
      sim::Recording rec = sim::simulate(o);
      const Result r = track_recording(rec, true);
      const TrajectoryError e = report(
          strprintf("sim %s %dx%d seed %d", s.path, s.width, s.height, seed), r, rec.groundtruth);
      if (s.width == 640) {
        (std::string(s.path) == "spin" ? spin_ate : walk_ate).push_back(e.ate_rmse_m);
        lost_frames += r.lost;
        loop_closures += r.loops;
      }
      if (std::string(s.path) == "spin") worst_yaw = std::max(worst_yaw, e.final_yaw_error_deg);
      if (seed == first_seed && s.width == 640 && std::string(s.path) == "spin") {
        fps = 1.0 / r.seconds_per_frame();
        cpu_fps = 1.0 / r.cpu_seconds_per_frame();
        std::printf(
            "  -> 640x480 speed %.1f fps wall, %.1f fps of thread CPU; 20 s scan: %d keyframes, map %zu points, tracker memory %.1f MB\n",
            fps, cpu_fps, r.keyframes, r.map_points, double(r.memory) / 1e6);
        first_spin = std::move(rec);
      }
    }

  // Real frames with ground truth (no IMU in them).
  const std::string tum = shared + "/data/tum_rgbd/fr1_xyz";
  const std::string icl = shared + "/data/icl_nuim_livingroom1/open3d_testdata_5frames";
  const auto tum_gt = read_tum_trajectory(tum + "/groundtruth.txt");
  const auto icl_gt = read_redwood_log(icl + "/trajectory.log");
  const Result r_tum = track_source(tum, false, -1);
  const Result r_icl = track_source(icl, false, -1);
  report("TUM fr1_xyz pair", r_tum, tum_gt);
  report("ICL-NUIM lr1 5 frames", r_icl, icl_gt);

  // The peer on the same frames: a prefix of the first simulated spin written as a TUM folder
  // (both read the same 16-bit PNGs), the TUM pair and the ICL frames. Ours without the IMU,
  // like Open3D; time per frame on one core each.
  std::printf(
      "\nside by side with Open3D 0.16 RGB-D odometry (hybrid term, frame to frame, OMP_NUM_THREADS=1):\n");
  std::printf("%-26s %10s %10s %8s %10s %10s %8s\n", "sequence", "ATE ours", "Open3D", "ratio",
              "ms ours", "Open3D", "speedup");
  sim::Recording prefix;
  prefix.room = first_spin.room;
  prefix.intrinsics = first_spin.intrinsics;
  const size_t n = std::min<size_t>(size_t(peer_frames), first_spin.frames.size());
  prefix.frames.assign(first_spin.frames.begin(), first_spin.frames.begin() + long(n));
  prefix.groundtruth.assign(first_spin.groundtruth.begin(),
                            first_spin.groundtruth.begin() + long(n));
  prefix.instance_images.assign(first_spin.instance_images.begin(),
                                first_spin.instance_images.begin() + long(n));
  for (const ImuSample& s : first_spin.imu)
    if (s.timestamp_ns <= prefix.frames.back().timestamp_ns) prefix.imu.push_back(s);
  const std::string sim_dir = (tmp / "sim_spin").string();
  sim::write_recording(prefix, sim_dir);
  struct PeerCase {
    std::string name, folder;
    std::vector<Pose> gt;
    double scale;
  };
  const std::vector<PeerCase> cases = {
      {strprintf("sim spin seed %d, %zu frames", first_seed, n), sim_dir, prefix.groundtruth, 5000},
      {"TUM fr1_xyz pair", tum, tum_gt, 5000},
      {"ICL-NUIM lr1 5 frames", icl, icl_gt, 1000}};
  double ate_ratio = 0, speedup = 0;
  bool peer_ok = true;
  for (const PeerCase& c : cases) {
    const Result ours = track_source(c.folder, false, -1);
    const CameraIntrinsics k = sensor::open_source(c.folder)->info().intrinsics;
    const Peer theirs = run_open3d(c.folder, k, c.scale, -1, (tmp / "open3d.txt").string());
    if (!theirs.ran) {
      std::printf("%-26s Open3D did not run: %s\n", c.name.c_str(), theirs.why.c_str());
      peer_ok = false;
      continue;
    }
    const TrajectoryError a = evaluate_trajectory(ours.trajectory, c.gt);
    const TrajectoryError b = evaluate_trajectory(theirs.trajectory, c.gt);
    // Two-frame sequences: the aligned ATE is zero by construction; compare the RPE there.
    const bool pair = ours.frames <= 2;
    const double mine = pair ? a.rpe_trans_m : a.ate_rmse_m,
                 peer = pair ? b.rpe_trans_m : b.ate_rmse_m;
    const double ratio = peer > 0 ? mine / peer : 0;
    const double sp =
        ours.seconds_per_frame() > 0 ? theirs.seconds_per_pair / ours.seconds_per_frame() : 0;
    std::printf("%-26s %10.4f %10.4f %8.2f %10.2f %10.1f %8.1f%s\n", c.name.c_str(), mine, peer,
                ratio, 1e3 * ours.seconds_per_frame(), 1e3 * theirs.seconds_per_pair, sp,
                pair ? "  (RPE m)" : "");
    if (&c == &cases.front()) ate_ratio = ratio, speedup = sp;
  }
  fs::remove_all(tmp);

  std::printf("\n");
  const char* which = held_out ? "held-out" : "tuning-seed";
  // One core's worth: thread CPU time, which background load does not inflate; wall beside it.
  std::printf("goal track_fps_640x480: %.1f fps of thread CPU, wall %.1f (target >= 60) %s\n",
              cpu_fps, fps, verdict(cpu_fps >= 60));
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty()      ? 0.0
           : v.size() % 2 ? v[v.size() / 2]
                          : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
  };
  const double worst_ate =
      spin_ate.empty() ? 0.0 : *std::max_element(spin_ate.begin(), spin_ate.end());
  std::printf("640x480 %s seeds: %d spins, %d walks, %d frames lost, %d loop closures\n", which,
              spins, walks, lost_frames, loop_closures);
  std::printf("goal spin_ate_median: %.4f m of %d %s spins (target <= 0.01) %s\n", median(spin_ate),
              spins, which, verdict(median(spin_ate) <= 0.01));
  std::printf("goal spin_ate_worst: %.4f m of %d %s spins (target <= 0.02) %s\n", worst_ate, spins,
              which, verdict(worst_ate <= 0.02));
  std::printf("goal walk_ate_median: %.4f m of %d %s walks (target <= 0.02) %s\n", median(walk_ate),
              walks, which, verdict(median(walk_ate) <= 0.02));
  std::printf("goal spin_final_yaw_error: %.3f deg worst of %d %s spins (target <= 0.5) %s\n",
              worst_yaw, spins, which, verdict(worst_yaw <= 0.5));
  if (peer_ok) {
    std::printf("goal ate_vs_open3d: %.2f ours / theirs (target <= 1) %s\n", ate_ratio,
                verdict(ate_ratio <= 1));
    std::printf("goal speed_vs_open3d: %.1f x (target >= 1) %s\n", speedup, verdict(speedup >= 1));
  } else {
    std::printf("goal ate_vs_open3d: n/a (Open3D did not run) short\n");
  }
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_bench_track;
const hida::cli::Command hida_bench_track = {"track", "tracking speed, memory, accuracy vs Open3D",
                                             &run};
