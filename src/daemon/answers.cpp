#include "answers.hpp"

#include <nlohmann/json.hpp>

#include "hida/core/labels.hpp"
#include "hida/core/log.hpp"

namespace hida::daemon {

Answer answer_command(const Scene* scene, const Pose& camera, const voice::UserCommand& command,
                      const guidance::Settings& settings, wording::Speech& speech) {
  using voice::CommandKind;
  if (!scene) return {wording::kNoSceneYet};
  if (command.kind == CommandKind::more) return {speech.more()};
  if (command.kind == CommandKind::repeat) return {speech.repeat()};
  const guidance::WearerPose pose = guidance::wearer_pose_from_camera(
      scene->segmentation.floor_from_map * camera.world_from_sensor);
  const wording::Phrasing phrasing = wording::phrasing_of(settings);
  if (command.kind != CommandKind::find) {
    Answer a;
    a.pose = pose;
    a.obstacles = guidance::avoid_obstacles(scene->model, pose, settings.range_m);
    a.words = speech.say(wording::describe(scene->model, *a.obstacles, phrasing));
    return a;
  }
  if (!scene->recognised) return {wording::kCannotRecognise};
  const std::string name(kClasses[size_t(command.class_index)].name);
  const auto found = guidance::find_object(scene->model, pose, name);
  // One log line: the journal shows each line as an entry. Built only when info is logged: the
  // arguments are evaluated before log::info looks at the level.
  if (log::enabled(log::Level::info))
    log::info("find %s: %s", name.c_str(),
              nlohmann::json::parse(guidance::to_json(scene->model, found)).dump().c_str());
  Answer a;
  a.words = speech.say(wording::describe(scene->model, found, phrasing));
  a.found = found.object;
  a.pose = pose;
  a.find = found;
  return a;
}

}  // namespace hida::daemon
