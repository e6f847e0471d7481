// `hida eval --pred DIR --gt DIR [--json]`: ScanNet's semantic-instance evaluation.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "hida/core/cli.hpp"
#include "hida/perception/scannet_eval.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{"Score a ScanNet instance submission with the benchmark's protocol (AP, AP50, AP25)",
               "hida eval"};
  std::string pred, gt;
  bool json = false;
  app.add_option("--pred", pred, "submission folder: <scene>.txt + its mask files")->required();
  app.add_option(
         "--gt", gt,
         "ground truth: <scene>.txt per-vertex ids, <scene>_{sem,ins}_label_all.npy, or <scene>.ply")
      ->required();
  app.add_flag("--json", json,
               "print one JSON object {AP, AP50, AP25, classes} instead of the table");
  HIDA_CLI_PARSE(app, argc, argv);
  const auto scenes = hida::perception::load_submission(pred, gt);
  const auto result = hida::perception::evaluate_instances(scenes);
  if (json) std::printf("%s\n", hida::perception::format_eval_json(result).c_str());
  else
    std::printf("evaluated %d scans\n%s", result.scenes,
                hida::perception::format_eval_table(result).c_str());
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_command_eval;
const hida::cli::Command hida_command_eval = {
    "eval", "ScanNet instance evaluation (AP / AP50 / AP25)", &run};
