// The beacon after a find, driven by the daemon's main loop: each update turns the tracker's
// latest pose into a cue toward the found object (guidance::beacon_cue), until the wearer is
// there, tracking has been lost for a while, or it is stopped.
#pragma once

#include <memory>
#include <string>

#include "hida/guidance/guidance.hpp"
#include "scan.hpp"

namespace hida::daemon {

class Beacon {
 public:
  static constexpr double kUpdateS = 0.05;  // 20 Hz: the pan keeps up with a turning wearer
  static constexpr double kLostS = 2.0;     // tracking lost this long ends the beacon

  struct Update {
    enum class Kind { none, moved, reached, lost } kind = Kind::none;
    guidance::BeaconCue cue;
  };

  void start(std::shared_ptr<const Scene> scene, int object, double now_s);
  void stop() { scene_.reset(); }  // keeps the counts for the journal's line
  void reset() { stop(), updates_ = 0; }
  bool active() const { return scene_ != nullptr; }
  const std::string& target() const { return target_; }  // the object's class name

  // `now_s`: the caller's clock. Updates at most every kUpdateS (else kind none); a reached or
  // lost update also stops the beacon.
  Update update(const TrackingSnapshot& tracking, double now_s);
  // Updates since start() and their rate: what the journal says when a beacon ends.
  int updates() const { return updates_; }
  double rate_hz(double now_s) const {
    return now_s > started_s_ ? updates_ / (now_s - started_s_) : 0.0;
  }

 private:
  std::shared_ptr<const Scene> scene_;
  int object_ = -1;
  std::string target_;  // outlives scene_: the journal names it once the beacon has ended
  double started_s_ = 0, last_update_s_ = -1e9;
  int updates_ = 0;
  double lost_since_s_ = -1;
};

}  // namespace hida::daemon
