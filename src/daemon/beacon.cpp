#include "beacon.hpp"

#include "hida/core/labels.hpp"

namespace hida::daemon {

void Beacon::start(std::shared_ptr<const Scene> scene, int object, double now_s) {
  scene_ = std::move(scene);
  object_ = object;
  const int c = scene_->model.objects[size_t(object)].class_index;
  target_ = c >= 0 && c < kNumClasses ? std::string(kClasses[size_t(c)].name) : "object";
  started_s_ = now_s;
  last_update_s_ = -1e9;
  updates_ = 0;
  lost_since_s_ = -1;
}

Beacon::Update Beacon::update(const TrackingSnapshot& tracking, double now_s) {
  Update u;
  if (!scene_ || now_s - last_update_s_ < kUpdateS) return u;
  last_update_s_ = now_s;
  ++updates_;
  if (tracking.quality.lost) {
    if (lost_since_s_ < 0) lost_since_s_ = now_s;
    if (now_s - lost_since_s_ >= kLostS) {
      u.kind = Update::Kind::lost;
      stop();
    }
    return u;  // held where it was while tracking may still come back
  }
  lost_since_s_ = -1;
  const guidance::WearerPose wearer = guidance::wearer_pose_from_camera(
      scene_->segmentation.floor_from_map * tracking.pose.world_from_sensor);
  u.cue = guidance::beacon_cue(scene_->model, wearer, object_);
  u.kind = u.cue.reached ? Update::Kind::reached : Update::Kind::moved;
  if (u.cue.reached) stop();
  return u;
}

}  // namespace hida::daemon
