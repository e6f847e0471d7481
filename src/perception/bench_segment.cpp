// `hida bench segment`: PRE / BB / CL / S&P on the real ScanNet room and a simulated room,
// beside the HIDA paper's GPU-laptop numbers and PCL's stock filters as the pre-processing
// baseline (same process, same input).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <functional>
#include <optional>
#include <random>
#include <thread>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "hida/core/log.hpp"
#include "hida/perception/perception.hpp"
#include "pcl_stages.hpp"
#include "hida/nn/nn.hpp"
#include "hida/sim/sim.hpp"

namespace {

using hida::perception::PointPredictions;
constexpr double kPaperPre = 2.48, kPaperBackbone = 1.50, kPaperCluster = 0.29,
                 kPaperScoreNms = 0.37;

// Seconds of process CPU time (all threads), best of `reps` runs. CPU time, not wall time: the
// 2-core machines this runs on are shared (load averages of 10-20 while others build), which
// inflates wall time several-fold but not the work done. For the single-threaded stages it is
// the wall time of an idle machine; for two-threaded clustering it is an upper bound of it.
// The wall time of the best run is printed beside it for reference.
double g_last_wall = 0;
double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}
double best_of(int reps, const std::function<void()>& f) {
  double best = 1e30;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_now();
    f();
    const double cpu = cpu_now() - c0;
    if (cpu < best) {
      best = cpu;
      g_last_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
  }
  return best;
}

struct Row {
  std::string name;
  size_t points = 0;
  double pre = -1, bb = -1, cl = -1, sp = -1;  // CPU seconds
  double wall = 0;                             // wall seconds of the four stages' best runs
};

void print_row(const Row& r) {
  auto f = [](double v) { return v < 0 ? std::string("      -") : hida::strprintf("%7.3f", v); };
  std::printf("%-34s %8zu %s %s %s %s   %7.3f\n", r.name.c_str(), r.points, f(r.pre).c_str(),
              f(r.bb).c_str(), f(r.cl).c_str(), f(r.sp).c_str(), r.wall);
}

// PRE, then CL and S&P with the given predictions (oracle or network) on the levelled cloud.
// CL clusters with the model's ball radius, the oracle rows too, so that they bound its cost.
Row measure(const std::string& name, const hida::PointCloud& map,
            const hida::perception::Settings& cfg, const hida::nn::Model* model,
            float cluster_radius_m, int reps) {
  Row row;
  row.name = name;
  row.points = map.size();
  hida::perception::Preprocessed pre;
  row.pre = best_of(reps, [&] { pre = hida::perception::preprocess(map, cfg.preprocess); });
  row.wall += g_last_wall;
  PointPredictions pred;
  std::vector<float> scores;
  std::vector<std::vector<uint32_t>> proposals;
  hida::nn::PointOutputs out;
  if (model) {
    row.bb = best_of(1, [&] { out = model->forward(pre.cloud.xyz, pre.cloud.rgb); });
    row.wall += g_last_wall;
    pred.class_index.resize(pre.cloud.size());
    pred.offsets.resize(pre.cloud.size());
    for (size_t i = 0; i < pre.cloud.size(); ++i) {
      const float* l = out.semantic_logits.data() + i * hida::kNumClasses;
      pred.class_index[i] = int8_t(std::max_element(l, l + hida::kNumClasses) - l);
      pred.offsets[i] =
          Eigen::Vector3f(out.offsets[3 * i], out.offsets[3 * i + 1], out.offsets[3 * i + 2]);
    }
  }
  if (!model) {
    if (!pre.cloud.has_labels()) return row;
    pred = hida::perception::predictions_from_labels(pre.cloud);
  }
  hida::perception::ClusterOptions copt;
  copt.radius_m = cluster_radius_m;
  copt.threads = cfg.threads;
  row.cl = best_of(
      reps, [&] { proposals = hida::perception::cluster_proposals(pre.cloud.xyz, pred, copt); });
  row.wall += g_last_wall;
  std::vector<hida::Instance> inst;
  row.sp = best_of(reps, [&] {
    if (model) scores = model->score_clusters(out, pre.cloud.xyz, proposals);
    if (!model) scores = hida::perception::geometric_scores(pre.cloud.xyz, pred, proposals);
    inst = hida::perception::select_instances(proposals, scores, pred);
  });
  row.wall += g_last_wall;
  std::printf("  %s: %zu levelled points, %zu proposals, %zu instances\n", name.c_str(),
              pre.cloud.size(), proposals.size(), inst.size());
  return row;
}

// The real room replicated with 1 cm jitter until it has about `target` points: a dense
// tracker map stand-in for the 800k-point pre-processing goal.
hida::PointCloud densified(const hida::PointCloud& room, size_t target) {
  hida::PointCloud out;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> jitter(-0.01f, 0.01f);
  while (out.size() < target)
    for (size_t i = 0; i < room.size() && out.size() < target; ++i) {
      out.push_back_from(room, i);
      out.xyz.back() += Eigen::Vector3f(jitter(rng), jitter(rng), jitter(rng));
    }
  return out;
}

int run(int argc, char** argv) {
  CLI::App app{"Time perception's stages (PRE / BB / CL / S&P) against the HIDA paper and PCL",
               "hida bench segment"};
  std::string model_path = std::string(HIDA_SOURCE_DIR) + "/models/hida-ddunet-s.safetensors";
  int reps = 3;
  bool verbose = false;
  app.add_option("--model", model_path,
                 "weights for the BB column (skipped when the file is missing)");
  app.add_option("--reps", reps, "repetitions per stage (best is reported)");
  app.add_flag("--verbose", verbose, "log each pre-processing step's time");
  HIDA_CLI_PARSE(app, argc, argv);
  if (verbose) hida::log::set_level(hida::log::Level::debug);
  const hida::perception::Settings settings;
  const std::string room_dir =
      std::string(HIDA_SHARED_DIR) + "/data/scannet_scene0000/scene0000_00";
  const hida::PointCloud room = hida::perception::read_cloud(room_dir);

  const hida::nn::Model* model = nullptr;
  float radius = hida::perception::ClusterOptions{}.radius_m;
  std::optional<hida::nn::Model> loaded;
  if (std::filesystem::exists(model_path)) {
    loaded.emplace(hida::nn::Model::load(model_path, settings.threads));
    model = &*loaded;
    radius = model->cluster_radius_m();
    std::printf("model: %s (%s, cluster radius %.3f m)\n", model_path.c_str(),
                model->architecture().c_str(), radius);
  } else {
    std::printf(
        "model: %s not found; BB not measured, CL and S&P on ground-truth (oracle) predictions\n",
        model_path.c_str());
  }

  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) < 0) load[0] = -1;
  std::printf(
      "\nCPU seconds per stage, best of %d (load average %.1f on %u cores; wall = the same runs' wall time)\n",
      reps, load[0], std::thread::hardware_concurrency());
  std::printf("%-34s %8s %7s %7s %7s %7s   %7s\n", "input", "points", "PRE", "BB", "CL", "S&P",
              "wall");
  std::vector<Row> rows;
  rows.push_back(measure("scene0000_00 (real, ScanNet)", room, settings, model, radius, reps));
  if (model) rows.push_back(measure("scene0000_00 oracle", room, settings, nullptr, radius, reps));
  {
    const hida::sim::Room sim_room = hida::sim::generate_room(1);
    double spacing = 0.02;
    hida::PointCloud samples = sim_room.surface_samples(spacing);
    spacing *= std::sqrt(double(samples.size()) / 150000.0);
    samples = sim_room.surface_samples(spacing);
    rows.push_back(measure(hida::strprintf("sim room seed 1 (%.3f m spacing)", spacing), samples,
                           settings, model, radius, reps));
  }
  const hida::PointCloud dense = densified(room, 800000);
  Row dense_row;
  dense_row.name = "scene0000_00 x10 jittered";
  dense_row.points = dense.size();
  dense_row.pre = best_of(reps, [&] { hida::perception::preprocess(dense, settings.preprocess); });
  dense_row.wall = g_last_wall;
  rows.push_back(dense_row);
  for (const Row& r : rows) print_row(r);
  std::printf("%-34s %8s %7.2f %7.2f %7.2f %7.2f\n", "HIDA paper (GPU laptop)", "?", kPaperPre,
              kPaperBackbone, kPaperCluster, kPaperScoreNms);

  const double pcl = best_of(
      1, [&] { hida::perception::pcl_voxel_sor(dense.xyz, float(settings.preprocess.voxel_m)); });
  std::printf(
      "\nbaseline PCL VoxelGrid + StatisticalOutlierRemoval (k=20) on the same %zu points: %.3f s; ours %.3f s (%.1fx faster)\n",
      dense.size(), pcl, dense_row.pre, pcl / dense_row.pre);
  const Row& real = rows.front();
  auto ratio = [](double paper, double ours) {
    return ours > 1e-4 ? hida::strprintf("%.0fx", paper / ours) : std::string("-");
  };
  std::printf("paper / here on the real room: PRE %s, BB %s, CL %s, S&P %s\n",
              ratio(kPaperPre, real.pre).c_str(), ratio(kPaperBackbone, real.bb).c_str(),
              ratio(kPaperCluster, real.cl).c_str(), ratio(kPaperScoreNms, real.sp).c_str());
  // CL and S&P cost what the predictions make them cost: a network that finds little is cheap to
  // cluster. The goals take the worse of the network's row and the oracle's (every real
  // instance found, shifted points piled exactly at the centres: the 1000-neighbour cap's case).
  const Row& cl_row = model && rows[1].cl > real.cl ? rows[1] : real;
  const Row& sp_row = model && rows[1].sp > real.sp ? rows[1] : real;
  std::printf(
      "goals below: CPU seconds except total_wall; CL from the %s row, S&P from the %s row\n\n",
      cl_row.name.c_str(), sp_row.name.c_str());

  auto goal = [](const char* name, double v, double target) {
    if (v < 0) std::printf("goal %s: not measured (target <= %.2f s) short\n", name, target);
    else
      std::printf("goal %s: %.3f s (target <= %.2f) %s\n", name, v, target,
                  v <= target ? "ok" : "short");
  };
  goal("pre_800k", dense_row.pre, 0.10);
  goal("cluster", cl_row.cl, 0.05);
  goal("score_nms", sp_row.sp, 0.10);
  // The wearer waits wall time: the network runs on every core, so its CPU seconds overstate
  // the wait. Total = the real room's wall time, with the oracle's CL / S&P when those are worse.
  const double total = real.bb < 0 ? -1
                                   : real.wall + std::max(0.0, cl_row.cl - real.cl) +
                                         std::max(0.0, sp_row.sp - real.sp);
  goal("total_wall", total, 0.70);
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_bench_segment;
const hida::cli::Command hida_bench_segment = {"segment", "perception stages: PRE / BB / CL / S&P",
                                               &run};
