// The data behind an answer as JSON: floor-frame and wearer-frame geometry, so a sighted helper
// (or a test) can check what was said against where things are.
#include <nlohmann/json.hpp>

#include "hida/core/labels.hpp"
#include "hida/guidance/guidance.hpp"
#include "guidance/geometry.hpp"

namespace hida::guidance {

namespace {

using nlohmann::json;

json xy(const Eigen::Vector2d& p) { return json::array({p.x(), p.y()}); }

std::string class_name(int c) {
  return c >= 0 && c < kNumClasses ? std::string(kClasses[c].name) : "unknown";
}

json pose_json(const WearerPose& p) { return {{"x", p.x}, {"y", p.y}, {"yaw", p.yaw}}; }

const char* certainty_name(Certainty c) {
  return c == Certainty::certain ? "certain" : c == Certainty::maybe ? "maybe" : "unnamed";
}

// An object as named: class, score and how sure ("certain": false for a maybe or an unnamed one).
json object_json(const SceneModel& scene, int k) {
  const SceneObject& o = scene.objects[k];
  return {{"index", k},
          {"instance_id", o.instance_id},
          {"class", class_name(o.class_index)},
          {"score", o.score},
          {"certain", o.certainty == Certainty::certain},
          {"certainty", certainty_name(o.certainty)}};
}

json obstacle_json(const SceneModel& scene, const Obstacle& o) {
  json j = {{"class", class_name(o.class_index)},
            {"certain", o.certainty == Certainty::certain},
            {"certainty", certainty_name(o.certainty)},
            {"distance_m", o.distance_m},
            {"sector", o.sector},
            {"span", json::array({o.span_first, o.span_last})},
            {"nearest_wearer", xy(o.nearest)}};
  if (o.object >= 0) {
    j["object"] = o.object;
    j["instance_id"] = scene.objects[o.object].instance_id;
    j["objects"] = json::array();
    for (int k : o.objects) j["objects"].push_back(object_json(scene, k));
  }
  return j;
}

json sectors_json(const std::array<bool, kSectors>& flags) {
  json a = json::array();
  for (int s = 0; s < kSectors; ++s)
    if (flags[s]) a.push_back(s);
  return a;
}

}  // namespace

std::string to_json(const SceneModel& scene, const ObstacleReport& rep) {
  json j = {{"query", "obstacles"}, {"pose", pose_json(rep.pose)}, {"range_m", rep.range_m}};
  j["obstacles"] = json::array();
  for (const Obstacle& o : rep.obstacles) j["obstacles"].push_back(obstacle_json(scene, o));
  j["free"] = json::array();
  for (const FreeDirection& f : rep.free)
    j["free"].push_back(
        {{"sector", f.sector}, {"bearing_rad", f.bearing_rad}, {"width_rad", f.width_rad}});
  j["blocked_sectors"] = sectors_json(rep.blocked);
  j["unscanned_sectors"] = sectors_json(rep.unscanned);
  j["unscanned_fallback"] = rep.unscanned_fallback;
  return j.dump(2);
}

std::string to_json(const SceneModel& scene, const FindReport& rep) {
  json j = {{"query", "find"},
            {"asked", rep.asked},
            {"asked_class", class_name(rep.asked_class)},
            {"found", rep.object >= 0}};
  j["unscanned_sectors"] = sectors_json(rep.unscanned);
  if (rep.object >= 0) {
    const SceneObject& o = scene.objects[rep.object];
    j["object"] = object_json(scene, rep.object);
    j["object"].update({{"distance_m", rep.view.distance_m},
                        {"sector", rep.view.sector},
                        {"span", json::array({rep.view.span_first, rep.view.span_last})},
                        {"nearest_wearer", xy(rep.view.nearest)},
                        {"centroid_floor", xy(o.centroid.cast<double>())}});
    j["walking_m"] = rep.walking_m;
    j["straight"] = rep.straight;
    j["first_leg"] = {{"sector", rep.first_leg_sector},
                      {"bearing_rad", rep.first_leg_bearing},
                      {"distance_m", rep.first_leg_m}};
    j["on_the_way"] = json::array();
    for (const Obstacle& ob : rep.on_the_way) j["on_the_way"].push_back(obstacle_json(scene, ob));
    // Every tenth cell of the route is plenty for a drawing.
    json path = json::array();
    for (size_t i = 0; i < rep.path.size(); i += 10) path.push_back(xy(rep.path[i]));
    if (!rep.path.empty() && (rep.path.size() - 1) % 10 != 0) path.push_back(xy(rep.path.back()));
    j["path_floor"] = path;
  }
  return j.dump(2);
}

std::string summary_json(const SceneModel& scene, const WearerPose& pose, std::string_view said) {
  json j = {{"query", "summary"},
            {"pose", pose_json(pose)},
            {"said", said},
            {"thresholds", scene.confidence.source}};
  j["objects"] = json::array();
  for (const ObjectView& v : view_objects(scene, pose)) {
    if (scene.objects[v.object].footprint.empty()) continue;
    json o = object_json(scene, v.object);
    o.update({{"group", scene.objects[v.object].group},
              {"distance_m", v.distance_m},
              {"sector", v.sector},
              {"where", region_words(v.sector)}});
    j["objects"].push_back(o);
  }
  return j.dump(2);
}

}  // namespace hida::guidance
