// hidad's perception worker: a finished map through segmentation and guidance's scene model,
// the result to the dialogue, then to disk. One map at a time: the queue holds one job and
// refuses a second (the tracking thread then saves that one unsegmented).
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <stop_token>
#include <thread>

#include "hida/config/config.hpp"
#include "hida/core/bounded_queue.hpp"
#include "hida/core/heartbeat.hpp"
#include "hida/nn/nn.hpp"
#include "scan.hpp"
#include "scan_archive.hpp"

namespace hida::daemon {

// A model and what status says about it: its architecture, or why there is none.
struct LoadedModel {
  std::shared_ptr<const nn::Model> model;
  std::string description;
};
// Loads the model the settings name and checks that it gives finite outputs; throws hida::Error
// naming the file.
LoadedModel load_model(const perception::Settings& settings);
// One segmentation of a built-in room, so that the wearer's first scan does not pay for the
// process's first pass (code paged in, memory first touched). Logs its failure, never throws.
void warm_up(const nn::Model& model, const perception::Settings& settings);

class PerceptionWorker {
 public:
  struct Hooks {
    std::function<Config()> config;
    std::function<std::shared_ptr<const nn::Model>()> model;  // null: geometry only
    // The spoken result ("Ready. ...": "Done. Thinking." has already told the scan is over), or ok = false and why not.
    std::function<void(bool ok, const std::string& text)> result;
  };
  // `warmed`: the model warm_up() already ran on (a different one is warmed before its first use).
  PerceptionWorker(ScanArchive& archive, Hooks hooks, std::shared_ptr<const nn::Model> warmed);
  ~PerceptionWorker();  // stops and joins; a map still queued is saved unsegmented

  bool submit(MapJob&& job) { return jobs_.push(std::move(job)); }  // false: one is queued already
  bool busy() const { return busy_ || jobs_.size() > 0; }
  std::shared_ptr<const Scene> scene() const;
  int saved_scan() const { return saved_scan_; }  // id of the last scene saved, 0 = none
  // The id `scene` was saved under; nullopt while it is being saved, or if it could not be.
  std::optional<int> saved_id(const Scene* scene) const;
  double stalled_s() const { return beat_.age_s(); }

 private:
  void loop(std::stop_token stop, std::shared_ptr<const nn::Model> warmed);
  void process(const MapJob& job);

  ScanArchive& archive_;
  const Hooks hooks_;
  BoundedQueue<MapJob> jobs_{1, BoundedQueue<MapJob>::WhenFull::refuse};
  std::atomic<bool> busy_{false};
  std::atomic<int> saved_scan_{0};
  mutable std::mutex scene_mutex_;
  std::shared_ptr<const Scene> scene_;      // guarded by scene_mutex_
  std::weak_ptr<const Scene> saved_scene_;  // the scene saved_scan_ holds; guarded by scene_mutex_
  Heartbeat beat_;
  std::jthread thread_;  // last: started once everything above exists
};

}  // namespace hida::daemon
