// `hida segment CLOUD --model M --out DIR [--timing]`: a map in, instances out, in the formats a
// person (labelled PLY, JSON summary) and the ScanNet benchmark (submission folder) read.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "hida/core/cli.hpp"
#include "hida/config/config.hpp"
#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/labels.hpp"
#include "hida/perception/perception.hpp"
#include "hida/nn/nn.hpp"

namespace {

// The HIDA paper's laptop (GPU), scan end to result, per stage.
constexpr double kPaperPre = 2.48, kPaperBackbone = 1.50, kPaperCluster = 0.29,
                 kPaperScoreNms = 0.37;

void print_timing(const hida::perception::StageTiming& t, bool with_model) {
  std::printf("%-6s %10s %12s\n", "stage", "here [s]", "paper [s]");
  auto row = [](const char* name, double here, double paper, bool ran) {
    if (ran) std::printf("%-6s %10.3f %12.2f\n", name, here, paper);
    else std::printf("%-6s %10s %12.2f\n", name, "-", paper);
  };
  row("PRE", t.pre_s, kPaperPre, true);
  row("BB", t.backbone_s, kPaperBackbone, with_model);
  row("CL", t.cluster_s, kPaperCluster, with_model);
  row("S&P", t.score_nms_s, kPaperScoreNms, with_model);
  row("total", t.total_s(), kPaperPre + kPaperBackbone + kPaperCluster + kPaperScoreNms, true);
}

nlohmann::json summary(const hida::perception::Segmentation& seg, const std::string& input,
                       size_t input_points, const std::string& model) {
  using nlohmann::json;
  json j;
  j["input"] = input;
  j["input_points"] = input_points;
  j["points"] = seg.cloud.size();
  j["model"] = model.empty() ? json() : json(model);
  json m = json::array();
  for (int r = 0; r < 4; ++r) {
    json row = json::array();
    for (int c = 0; c < 4; ++c) row.push_back(seg.floor_from_map.matrix()(r, c));
    m.push_back(row);
  }
  j["floor_from_map"] = m;
  j["timing_s"] = {{"pre", seg.timing.pre_s},
                   {"backbone", seg.timing.backbone_s},
                   {"cluster", seg.timing.cluster_s},
                   {"score_nms", seg.timing.score_nms_s}};
  json insts = json::array();
  for (size_t k = 0; k < seg.instances.size(); ++k) {
    const hida::Instance& inst = seg.instances[k];
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo, sum = Eigen::Vector3f::Zero();
    for (uint32_t i : inst.points) {
      lo = lo.cwiseMin(seg.cloud.xyz[i]);
      hi = hi.cwiseMax(seg.cloud.xyz[i]);
      sum += seg.cloud.xyz[i];
    }
    const Eigen::Vector3f c = sum / float(std::max<size_t>(inst.points.size(), 1));
    insts.push_back({{"id", k + 1},
                     {"class", std::string(hida::kClasses[inst.class_index].name)},
                     {"nyu40_id", hida::kClasses[inst.class_index].nyu40_id},
                     {"score", inst.score},
                     {"points", inst.points.size()},
                     {"centre", {c.x(), c.y(), c.z()}},
                     {"min", {lo.x(), lo.y(), lo.z()}},
                     {"max", {hi.x(), hi.y(), hi.z()}}});
  }
  j["instances"] = insts;
  return j;
}

int run(int argc, char** argv) {
  CLI::App app{"Segment a scanned map into scored 3D instances (PointGroup pipeline)",
               "hida segment"};
  std::string cloud_path, model_path, out_dir, config_path;
  std::vector<double> gravity;
  bool timing = false, no_model = false;
  app.add_option("cloud", cloud_path,
                 "map: .ply (ScanNet / simulator), .pcd, or a <scene>_vert_all.npy (or its folder)")
      ->required();
  app.add_option(
      "--model", model_path,
      "network weights (.safetensors); default: perception.model of the config (the bundled model)");
  app.add_flag("--no-model", no_model,
               "geometry only: pre-process and level the cloud, no network");
  app.add_option(
         "--out", out_dir,
         "output folder: <scene>.txt + pred_mask/ (ScanNet submission), <scene>_labelled.ply, <scene>.json")
      ->required();
  app.add_option("--gravity", gravity,
                 "gravity direction in the map frame (3 numbers), e.g. from the IMU")
      ->expected(3)
      ->delimiter(',');
  app.add_option("--config", config_path, "hida.yaml to take the perception section from");
  app.add_flag("--timing", timing, "print the PRE / BB / CL / S&P breakdown beside the paper's");
  HIDA_CLI_PARSE(app, argc, argv);

  const hida::Config config = config_path.empty() ? hida::Config{} : hida::load_config(config_path);
  if (no_model) model_path.clear();
  else if (model_path.empty()) model_path = hida::resolve_data_path(config.perception.model);
  const hida::PointCloud map = hida::perception::read_cloud(cloud_path);
  std::optional<Eigen::Vector3d> g;
  if (!gravity.empty()) g = Eigen::Vector3d(gravity[0], gravity[1], gravity[2]);

  hida::perception::Segmentation seg;
  if (!model_path.empty()) {
    const hida::nn::Model model = hida::nn::Model::load(model_path, config.perception.threads);
    seg = hida::perception::segment(map, &model, config.perception, g ? &*g : nullptr);
  } else {
    seg = hida::perception::segment(map, nullptr, config.perception, g ? &*g : nullptr);
  }

  const std::string scene = hida::perception::scene_name(cloud_path);
  std::filesystem::create_directories(out_dir);
  hida::perception::write_submission(out_dir, scene, seg, map.size());
  hida::write_ply((std::filesystem::path(out_dir) / (scene + "_labelled.ply")).string(), seg.cloud);
  hida::write_text_file_atomically((std::filesystem::path(out_dir) / (scene + ".json")).string(),
                                   summary(seg, cloud_path, map.size(), model_path).dump(2) + "\n");
  std::printf("%s: %zu points -> %zu levelled, %zu instances -> %s\n", scene.c_str(), map.size(),
              seg.cloud.size(), seg.instances.size(), out_dir.c_str());
  if (timing) print_timing(seg.timing, !model_path.empty());
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_command_segment;
const hida::cli::Command hida_command_segment = {"segment",
                                                 "segment a map into scored 3D instances", &run};
