#pragma once

#include <optional>
#include <string>

#include "hida/core/pose.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/voice/voice.hpp"
#include "hida/wording/wording.hpp"
#include "scan.hpp"

namespace hida::daemon {

// What answers a query (find, obstacles, more, repeat) on the last scene, for the wearer where
// they stand and look now (`camera`, the tracker's latest pose in the map frame), not where the
// scan began. `scene` null: no scan yet. `speech` keeps what "more" and "repeat" go on with.
struct Answer {
  std::string words;
  int found = -1;  // a find's object (SceneModel::objects), for the beacon; -1 none
  // What was answered, for the answer's top view: the wearer's pose and the report.
  guidance::WearerPose pose{};
  std::optional<guidance::ObstacleReport> obstacles{};
  std::optional<guidance::FindReport> find{};
};
Answer answer_command(const Scene* scene, const Pose& camera, const voice::UserCommand& command,
                      const guidance::Settings& settings, wording::Speech& speech);

}  // namespace hida::daemon
