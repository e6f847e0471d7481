// hidad's Daemon: the composition root's state and its main-thread methods (daemon.cpp). Only
// daemon.cpp includes this.
#pragma once

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "control_protocol.hpp"
#include "hida/config/config.hpp"
#include "hida/core/bounded_queue.hpp"
#include "hida/core/json_text.hpp"
#include "hida/daemon/daemon.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/voice/voice.hpp"
#include "hida/wording/wording.hpp"
#include "beacon.hpp"
#include "perception_worker.hpp"
#include "scan_archive.hpp"
#include "tracking_thread.hpp"

namespace hida::daemon {

// One item of the main thread's inbox: an event for the dialogue, optionally with a reply
// channel (hidactl waits for what its command made the daemon say).
struct InboxItem {
  voice::Event event;
  std::shared_ptr<std::promise<std::string>> reply;
};

class Daemon {
 public:
  Daemon(const DaemonOptions& options, DaemonSignals& signals)
      : options_(options), signals_(signals) {
    apply_config(read_config());
    dialogue_ = voice::Dialogue(voice::DialogueOptions::from(config_.voice));
    start_ = Clock::now();
  }

  int run();

 private:
  // --- setup ---
  Config read_config() const;  // the file and the command line's overrides; throws hida::Error
  void apply_config(const Config& c);
  void set_model(LoadedModel loaded);
  void reload();
  void start_threads();
  void start_voice();
  // --- main thread ---
  void handle(InboxItem item);
  void execute(const voice::Action& a, std::string* reply);
  void answer_query(const voice::Action& a, std::string* reply);
  void update_beacon();  // each turn of the main loop: the pan follows the wearer
  void end_beacon(const char* why);
  // The answer's top view, route drawn, beside its scan (answer-N-WHAT.png); logged if it fails.
  void save_answer_view(const Scene& scene, const Answer& answer);
  void speak(const std::string& text, voice::Priority priority, std::string* reply);
  voice::Event event(voice::Event::Kind kind) const {
    voice::Event e{kind};
    e.t = now_s();
    return e;
  }
  double now_s() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  std::string control(const std::string& line);
  StatusView status_view() const;
  // One JSON line to `hidactl watch`, with the daemon's clock ("t", seconds since start).
  void publish(nlohmann::json event) {
    if (!control_) return;
    event["t"] = std::round(now_s() * 1000) / 1000;
    control_->publish(json_text(event));
  }
  void feed_watchdog();
  bool replay_finished();

  const DaemonOptions options_;
  DaemonSignals& signals_;
  Clock::time_point start_;

  // The config and the model are replaced on SIGHUP by main while other threads use them:
  // they take copies under `shared_mutex_`.
  mutable std::mutex shared_mutex_;
  Config config_;
  std::shared_ptr<const nn::Model> model_;
  std::string model_description_;  // architecture, or why objects cannot be recognised
  Config shared_config() const {
    std::lock_guard lock(shared_mutex_);
    return config_;
  }
  std::shared_ptr<const nn::Model> model() const {
    std::lock_guard lock(shared_mutex_);
    return model_;
  }

  BoundedQueue<InboxItem> inbox_{64};
  BoundedQueue<std::string> notices_{
      8};  // camera and storage notices from other threads, said by main
  voice::Dialogue dialogue_;
  std::atomic<voice::State> state_{voice::State::idle};  // dialogue_.state() for other threads
  wording::Speech speech_;
  Beacon beacon_;
  int answer_views_ = 0;  // answer top views written, numbering them
  std::unique_ptr<voice::Speaker> speaker_;
  std::unique_ptr<voice::Listener> listener_;
  std::unique_ptr<voice::ButtonWatcher> button_;
  std::atomic<bool> audio_in_ended_{false};
  std::FILE* transcript_ = nullptr;
  // When the last scan ended: the wearer's wait is measured to the first word after it (the
  // acknowledgement) and to the spoken result.
  std::optional<Clock::time_point> scan_end_;
  bool first_word_logged_ = false;

  // The tracking thread hands maps to the perception worker and both save through the archive:
  // run() stops them in that order.
  std::unique_ptr<ScanArchive> archive_;
  std::unique_ptr<PerceptionWorker> perception_;
  std::unique_ptr<TrackingThread> tracking_;
  std::unique_ptr<ControlServer> control_;
  Clock::time_point last_watchdog_{};
};

}  // namespace hida::daemon
