// `hida guide SCENE.ply --pose x,y,yaw --ask "find a chair"|"obstacles"`: what the wearer would
// hear at that pose, and the JSON behind it.
#include <numbers>
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>

#include "hida/core/cli.hpp"
#include "hida/config/config.hpp"
#include "hida/core/error.hpp"
#include "hida/core/instance.hpp"
#include "hida/core/point_cloud.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/wording/wording.hpp"

namespace {

using namespace hida;
using namespace hida::guidance;
using namespace hida::wording;

WearerPose parse_pose(const std::string& text) {
  double x = 0, y = 0, yaw_deg = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%lf,%lf,%lf%c", &x, &y, &yaw_deg, &tail) != 3 ||
      !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(yaw_deg))
    fail("--pose: expected x,y,yaw (metres, metres, degrees), got '%s'", text.c_str());
  return {x, y, yaw_deg * std::numbers::pi / 180};
}

int run(int argc, char** argv) {
  CLI::App app{"Say what guidance would say at a pose in a labelled scan"};
  std::string scene_path, pose_text, ask = "obstacles", png, config_path, wording, verbosity, units;
  double range = -1;
  bool json_only = false;
  app.add_option("scene", scene_path, "labelled PLY in the floor frame (z up, floor z = 0)")
      ->required();
  app.add_option("--pose", pose_text, "wearer pose x,y,yaw (metres, metres, degrees)")->required();
  app.add_option("--ask", ask, "\"obstacles\", \"find a chair\", \"where is the fridge\", ...");
  app.add_option("--range", range, "obstacle range in metres (default guidance.range_m)")
      ->check(CLI::PositiveNumber);
  app.add_option("--png", png, "write the top view here");
  app.add_option("--config", config_path, "hida.yaml (default: built-in defaults)");
  app.add_option("--wording", wording, "clock | relative (default guidance.wording)");
  app.add_option("--verbosity", verbosity,
                 "brief | normal | detailed (default guidance.verbosity)");
  app.add_option("--units", units, "metres | feet | steps (default guidance.units)");
  app.add_flag("--json", json_only,
               "print the answer as JSON (what the daemon saves) instead of the sentences");
  HIDA_CLI_PARSE(app, argc, argv);

  Config config = config_path.empty() ? Config{} : load_config(config_path);
  if (!wording.empty()) config.guidance.wording = wording;
  if (!verbosity.empty()) config.guidance.verbosity = verbosity;
  if (!units.empty()) config.guidance.units = units;
  if (range > 0) config.guidance.range_m = range;
  const Phrasing words = phrasing_of(config.guidance);
  const Verbosity level = parse_verbosity(config.guidance.verbosity);
  const WearerPose pose = parse_pose(pose_text);

  const PointCloud cloud = read_ply(scene_path);
  if (!cloud.has_labels())
    fail("%s: no per-point semantic and instance labels", scene_path.c_str());
  const SceneModel scene =
      build_scene(cloud, instances_from_labels(cloud), {pose.x, pose.y, 0}, config.guidance);

  const Request request = parse_request(ask);
  std::vector<Sentence> sentences;
  std::string json;
  ObstacleReport obstacles;
  FindReport found;
  bool is_find = false;
  switch (request.kind) {
    case Request::Kind::obstacles:
      obstacles = avoid_obstacles(scene, pose, config.guidance.range_m);
      sentences = describe(scene, obstacles, words);
      json = to_json(scene, obstacles);
      break;
    case Request::Kind::find:
      found = find_object(scene, pose, request.name);
      sentences = describe(scene, found, words);
      json = to_json(scene, found);
      is_find = true;
      break;
    default: fail("--ask: '%s' is neither \"obstacles\" nor \"find <object>\"", ask.c_str());
  }
  if (json_only) {
    std::printf("%s\n", json.c_str());
  } else {
    Speech speech(level);
    std::printf("say: %s\n", speech.say(sentences).c_str());
    while (speech.has_more()) std::printf("more: %s\n", speech.more().c_str());
  }
  if (!png.empty())
    write_top_view(png, scene, pose, is_find ? nullptr : &obstacles, is_find ? &found : nullptr);
  return 0;
}

}  // namespace

// A namespace-scope const has internal linkage: the extern declaration exports it.
extern const hida::cli::Command hida_command_guide;
const hida::cli::Command hida_command_guide = {
    "guide", "what guidance says at a pose in a labelled scan", &run};
