// hidad's wiring: the threads of ARCHITECTURE.md around the dialogue state machine.
//
//   sensor thread (SensorThread) --FrameRing--> tracking thread --coverage, pose--> main
//   tracking thread --map snapshot (queue of 1)--> perception worker --scene--> main
//   audio-in thread (Listener) --wake/command--> main;  main --speech--> audio-out (Speaker)
//   control socket thread --text commands--> main (entering where spoken commands do)
//
// The main thread owns the Dialogue; every other thread talks to it through one bounded inbox
// and reads shared state only through small mutex-protected snapshots.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <future>
#include <malloc.h>
#include <map>
#include <mutex>
#include <optional>
#include <unistd.h>
#include <thread>

#include <nlohmann/json.hpp>

#include "hida/core/bounded_queue.hpp"
#include "hida/core/cli.hpp"
#include "hida/config/config.hpp"
#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/heartbeat.hpp"
#include "hida/core/labels.hpp"
#include "hida/core/log.hpp"
#include "hida/daemon/daemon.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/nn/nn.hpp"
#include "hida/perception/perception.hpp"
#include "hida/sensor/sensor.hpp"
#include "hida/tracking/tracking.hpp"
#include "hida/voice/voice.hpp"

namespace hida::daemon {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

// What the tracking thread publishes for everybody else.
struct TrackingSnapshot {
  bool active = false;
  Pose pose;
  tracking::Quality quality;
  tracking::Coverage coverage;
  uint64_t frames = 0;
  double fps = 0;
  uint64_t dropped = 0;
};

// A finished scan as the main thread uses it.
struct Scene {
  perception::Segmentation segmentation;
  guidance::SceneModel model;
  bool recognised = false;  // a model ran (else geometry only)
  int saved_id = 0;
};

// A map handed from tracking to perception.
struct MapJob {
  PointCloud map;
  bool gravity_aligned = false;
  Eigen::Vector3d scan_origin = Eigen::Vector3d::Zero();  // map frame
  std::vector<Pose> trajectory;
  Clock::time_point scan_end;
};

// JSON text for hidactl and saved summaries. Strings come from files and paths (a model header,
// a folder name) and may hold bytes that are not UTF-8: they are replaced by U+FFFD, so that
// status keeps answering exactly when something is wrong with a file.
std::string json_text(const nlohmann::json& j, int indent = -1) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

MapJob map_job(const tracking::Tracker& tracker) {
  MapJob job;
  job.map = tracker.map();
  job.gravity_aligned = tracker.gravity_aligned();
  job.trajectory = tracker.trajectory();
  job.scan_origin = job.trajectory.empty() ? Eigen::Vector3d::Zero()
                                           : Eigen::Vector3d(job.trajectory.front().world_from_sensor.translation());
  job.scan_end = Clock::now();
  return job;
}

// A model and what status says about it: its architecture, or why there is none.
struct LoadedModel {
  std::shared_ptr<const nn::Model> model;
  std::string description;
};

// Loads the model the config names; throws hida::Error naming the file.
LoadedModel load_model(const Config& config);

// One item of the main thread's inbox: an event for the dialogue, optionally with a reply
// channel (hidactl waits for what its command made the daemon say).
struct InboxItem {
  voice::Event event;
  std::shared_ptr<std::promise<std::string>> reply;
};

// Where the wearer stands when the scan ends: the last camera pose, in the floor frame.
guidance::WearerPose wearer_at_end(const perception::Segmentation& seg, const MapJob& job) {
  return guidance::wearer_pose_from_camera(
      seg.floor_from_map * (job.trajectory.empty() ? Eigen::Isometry3d::Identity() : job.trajectory.back().world_from_sensor));
}

std::string class_list(const std::vector<Instance>& instances) {
  std::map<int, int> counts;
  for (const Instance& i : instances) ++counts[i.class_index];
  std::vector<std::pair<int, int>> sorted(counts.begin(), counts.end());
  std::sort(sorted.begin(), sorted.end(), [](auto a, auto b) { return a.second > b.second; });
  std::string out;
  const size_t shown = std::min<size_t>(sorted.size(), 4);
  for (size_t k = 0; k < shown; ++k) {
    auto [c, n] = sorted[k];
    const std::string name(kClasses[size_t(c)].name);
    std::string item;
    if (name == "otherfurniture") item = n == 1 ? "a piece of furniture" : std::to_string(n) + " pieces of furniture";
    else if (n == 1) item = "a " + name;
    else if (name == "bookshelf") item = std::to_string(n) + " bookshelves";
    else item = std::to_string(n) + " " + name + "s";
    if (!out.empty()) out += k + 1 == shown ? " and " : ", ";
    out += item;
  }
  return out;
}

class Daemon {
 public:
  Daemon(const DaemonOptions& options, DaemonSignals& signals) : options_(options), signals_(signals) {
    apply_config(read_config());
    dialogue_ = voice::Dialogue(voice::DialogueConfig::from(config_.voice));
    start_ = Clock::now();
  }

  int run();

 private:
  // --- setup ---
  Config read_config() const;  // the file and the command line's overrides; throws hida::Error
  void apply_config(const Config& c);
  void set_model(LoadedModel loaded);
  void reload();
  void start_voice();
  // --- main thread ---
  void handle(InboxItem item);
  void execute(const voice::Action& a, std::string* reply);
  void speak(const std::string& text, voice::Priority priority, std::string* reply);
  voice::Event event(voice::Event::Kind kind) const {
    voice::Event e{kind};
    e.t = now_s();
    return e;
  }
  double now_s() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  std::string control(const std::string& line);
  std::string status_text();
  void feed_watchdog();
  bool replay_finished();
  // --- tracking thread ---
  void tracking_loop(std::stop_token stop);
  void begin_scan();
  // --- perception worker ---
  void perception_loop(std::stop_token stop, std::shared_ptr<const nn::Model> warmed);
  void warm_up(const nn::Model& model, const Config& config);
  std::optional<SavedScan> store_scan(const PointCloud& cloud, const MapJob& job,
                                      const std::function<void(const std::string&, nlohmann::json&)>& add);
  void save_scan(Scene& scene, const MapJob& job, const Config& config);
  void save_unprocessed(const MapJob& job, const char* why);

  const DaemonOptions options_;
  DaemonSignals& signals_;
  Config config_;
  Clock::time_point start_;

  BoundedQueue<InboxItem> inbox_{64};
  voice::Dialogue dialogue_;
  std::unique_ptr<voice::Speaker> speaker_;
  std::unique_ptr<voice::Listener> listener_;
  std::unique_ptr<voice::ButtonWatcher> button_;
  std::atomic<bool> audio_in_ended_{false};
  std::FILE* transcript_ = nullptr;
  guidance::Speech speech_;
  // When the last scan ended: the wearer's wait is measured to the first word after it (the
  // acknowledgement) and to the spoken result.
  std::optional<Clock::time_point> scan_end_;
  bool first_word_logged_ = false;

  // The model and the config are replaced on SIGHUP by main while other threads use them:
  // they take copies under `shared_mutex_`.
  mutable std::mutex shared_mutex_;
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
  std::atomic<voice::State> state_{voice::State::idle};  // dialogue_.state() for other threads
  BoundedQueue<std::string> notices_{8};  // camera notices from the tracking thread, spoken by main
  std::unique_ptr<ScanStore> store_;
  std::unique_ptr<ControlServer> control_;

  // Tracking thread state and its commands from main.
  std::mutex tracking_mutex_;
  std::condition_variable tracking_cv_;
  enum class ScanCommand { none, start, stop_keep, stop_discard } scan_command_ = ScanCommand::none;
  TrackingSnapshot snapshot_;  // guarded by tracking_mutex_
  std::jthread tracking_thread_;
  Heartbeat tracking_beat_;

  BoundedQueue<MapJob> perception_jobs_{1, BoundedQueue<MapJob>::WhenFull::refuse};
  std::jthread perception_thread_;
  Heartbeat perception_beat_;
  std::atomic<bool> perception_busy_{false};

  std::mutex scene_mutex_;
  std::shared_ptr<const Scene> scene_;  // guarded by scene_mutex_
  Clock::time_point last_watchdog_{};
};

Config Daemon::read_config() const {
  Config c = options_.config_path.empty() ? Config{} : hida::load_config(options_.config_path);
  if (!options_.state_dir.empty()) c.daemon.state_dir = options_.state_dir;
  if (!options_.control_socket.empty()) c.daemon.control_socket = options_.control_socket;
  if (!options_.replay.empty()) c.sensor.source = options_.replay;
  return c;
}

void Daemon::apply_config(const Config& c) {
  log::set_level(log::parse_level(c.daemon.log_level));
  speech_.set_verbosity(guidance::parse_verbosity(c.guidance.verbosity));
  std::lock_guard lock(shared_mutex_);
  config_ = c;
}

// One forward pass on a small cube of points: weights that load but give NaN or infinite
// outputs (a damaged or badly trained file) would fail every scan, so they are refused here.
void check_model_outputs(const nn::Model& model, const std::string& path) {
  std::vector<Eigen::Vector3f> xyz;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j)
      for (int k = 0; k < 8; ++k) xyz.emplace_back(0.1f * float(i), 0.1f * float(j), 0.1f * float(k));
  const nn::PointOutputs out = model.forward(xyz, {});
  auto finite = [](const std::vector<float>& v) {
    return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
  };
  if (!finite(out.semantic_logits) || !finite(out.offsets) || !finite(out.features))
    fail("%s: the model gives non-finite outputs (NaN or infinite weights); not used", path.c_str());
}

LoadedModel load_model(const Config& config) {
  const std::string path = resolve_data_path(config.perception.model);
  auto model = std::make_shared<const nn::Model>(nn::Model::load(path, config.perception.threads));
  check_model_outputs(*model, path);
  log::notice("perception: model %s (%s)", path.c_str(), model->architecture().c_str());
  return {model, model->architecture()};
}

void Daemon::set_model(LoadedModel loaded) {
  std::lock_guard lock(shared_mutex_);
  model_ = std::move(loaded.model);
  model_description_ = std::move(loaded.description);
}

// SIGHUP: the new configuration and its model are both checked before either replaces the old,
// so that a bad file never costs the working model. Without a working model there is nothing
// to lose, and the configuration is taken even if its model fails too.
void Daemon::reload() {
  try {
    const Config c = read_config();
    LoadedModel loaded;
    try {
      loaded = load_model(c);
    } catch (const std::exception& e) {
      if (model()) throw;
      loaded.description = std::string("none: ") + e.what();
      log::error("perception: cannot load the model, obstacles only: %s", e.what());
    }
    apply_config(c);
    set_model(std::move(loaded));
    log::notice("hidad: configuration reloaded");
  } catch (const std::exception& e) {
    log::error("hidad: reload failed, keeping the old configuration and model: %s", e.what());
  }
}

void Daemon::start_voice() {
  // Audio out: the headset, or speech.wav + transcript.txt in replay.
  std::unique_ptr<voice::AudioSink> sink;
  if (!options_.audio_out.empty()) {
    fs::create_directories(options_.audio_out);
    sink = std::make_unique<voice::WavFileSink>(options_.audio_out + "/speech.wav", voice::kCaptureRate);
    transcript_ = std::fopen((options_.audio_out + "/transcript.txt").c_str(), "w");
    if (!transcript_) fail("%s: cannot write transcript.txt", options_.audio_out.c_str());
  } else {
    try {
      sink = voice::open_alsa_playback(config_.voice.playback_device);
    } catch (const std::exception& e) {
      // No headset: keep running (hidactl still answers, the log still tells the story).
      log::error("audio out: %s; speech goes to the log only", e.what());
      sink = std::make_unique<voice::NullSink>(voice::kCaptureRate);
    }
  }
  voice::SpeechStyle style;
  style.rate_wpm = config_.voice.speech_rate_wpm;
  speaker_ = std::make_unique<voice::Speaker>(std::move(sink), style, config_.voice.volume);
  speaker_->set_on_idle([this] { inbox_.push({event(voice::Event::Kind::speech_done), nullptr}); });

  // Audio in: the microphone, or the scripted WAV paced like one.
  const voice::RecognizerConfig rc = voice::RecognizerConfig::from(config_.voice);
  const std::string file = options_.audio_in;
  const std::string device = config_.voice.capture_device;
  voice::Listener::Opener open = [file, device]() -> std::unique_ptr<voice::AudioSource> {
    return file.empty() ? voice::open_alsa_capture(device) : voice::open_file_capture(file, true);
  };
  listener_ = std::make_unique<voice::Listener>(
      open, rc,
      [this](const voice::Recognition& r) {
        if (r.kind == voice::Recognition::Kind::wake) {
          log::notice("voice: wake word (score %.1f)", r.score);
          inbox_.push({event(voice::Event::Kind::wake), nullptr});
        } else if (r.kind == voice::Recognition::Kind::command) {
          log::notice("voice: command '%s' (score %.1f)", r.words.c_str(), r.score);
          voice::Event e = event(voice::Event::Kind::command);
          e.command = voice::parse_command(r.words);
          e.spoken = true;
          inbox_.push({e, nullptr});
        }
      },
      [this](const voice::ListenerStatus& s) {
        if (s.kind == voice::ListenerStatus::Kind::end) {
          audio_in_ended_ = true;
          log::info("audio in: end of %s", options_.audio_in.c_str());
        } else if (s.kind == voice::ListenerStatus::Kind::fault) {
          log::warn("audio in: %s (reconnecting)", s.detail.c_str());
        } else {
          log::notice("audio in: back (%s)", s.detail.c_str());
        }
      },
      config_.sensor.reconnect_max_s);
  if (!config_.voice.button_device.empty())
    button_ = std::make_unique<voice::ButtonWatcher>(config_.voice.button_device, [this] {
      voice::Event e = event(voice::Event::Kind::wake);
      e.button = true;
      inbox_.push({e, nullptr});
    });
}

int Daemon::run() {
  // Before the model's seconds of loading: a second hidad on this socket stops at once.
  check_socket_path(config_.daemon.control_socket);
  store_ = std::make_unique<ScanStore>(config_.daemon.state_dir + "/scans", config_.daemon.max_saved_scans,
                                       uint64_t(config_.daemon.max_saved_scans_mb) << 20);
  try {
    set_model(load_model(config_));
  } catch (const std::exception& e) {
    set_model({nullptr, std::string("none: ") + e.what()});
    log::error("perception: cannot load the model, obstacles only: %s", e.what());
  }
  if (model_) warm_up(*model_, config_);
  tracking_beat_.beat();
  perception_beat_.beat();
  tracking_thread_ = std::jthread([this](std::stop_token s) { tracking_loop(s); });
  perception_thread_ = std::jthread([this, warmed = model_](std::stop_token s) { perception_loop(s, warmed); });
  start_voice();
  fs::create_directories(fs::path(config_.daemon.control_socket).parent_path());
  control_ = std::make_unique<ControlServer>(config_.daemon.control_socket,
                                             [this](const std::string& l) { return control(l); });
  log::notice("hidad: ready (model: %s, state: %s, socket: %s)", model_description_.c_str(),
              config_.daemon.state_dir.c_str(), config_.daemon.control_socket.c_str());
  if (!model_)
    speak("I cannot recognise objects: the model file is missing or damaged. Obstacle warnings still work.",
          voice::Priority::normal, nullptr);
  notify_ready();
  notify_status("idle");

  voice::State last_state = dialogue_.state();
  while (!signals_.terminate) {
    if (signals_.reload.exchange(false)) reload();
    const double wait = std::clamp(dialogue_.deadline() - now_s(), 0.0, 0.1);
    if (auto item = inbox_.pop(std::chrono::milliseconds(int(wait * 1000) + 1))) handle(std::move(*item));
    handle({event(voice::Event::Kind::tick), nullptr});
    while (auto notice = notices_.try_pop()) speak(*notice, voice::Priority::urgent, nullptr);
    state_ = dialogue_.state();
    if (dialogue_.state() != last_state) {
      log::notice("dialogue: %s -> %s", voice::state_name(last_state), voice::state_name(dialogue_.state()));
      notify_status(voice::state_name(dialogue_.state()));
      last_state = dialogue_.state();
    }
    feed_watchdog();
    if (options_.exit_when_done && replay_finished()) {
      log::notice("hidad: replay finished");
      break;
    }
  }
  notify_stopping();
  log::notice("hidad: stopping");
  control_.reset();
  listener_.reset();
  button_.reset();
  inbox_.close();
  perception_jobs_.close();
  tracking_thread_.request_stop();
  tracking_cv_.notify_all();
  perception_thread_.request_stop();
  tracking_thread_ = {};
  perception_thread_ = {};
  if (speaker_) speaker_->wait_idle(1500ms);
  speaker_.reset();  // flushes speech.wav
  if (transcript_) std::fclose(transcript_);
  return 0;
}

bool Daemon::replay_finished() {
  using voice::State;
  const State s = dialogue_.state();
  return audio_in_ended_ && (s == State::idle || s == State::ready) && !perception_busy_ &&
         perception_jobs_.size() == 0 && speaker_->idle() && inbox_.size() == 0;
}

void Daemon::feed_watchdog() {
  const double interval = watchdog_interval_s();
  if (interval <= 0 || Clock::now() - last_watchdog_ < std::chrono::duration<double>(interval / 2)) return;
  // A thread that stopped beating (stuck, or died) starves the watchdog and systemd restarts us.
  // The perception worker may be busy for seconds on a big map; allow it more. Audio in sleeps
  // up to its reconnect back-off between attempts; audio out only counts while it plays.
  const double listener_s = listener_ && !audio_in_ended_ ? listener_->stalled_s() : 0.0;  // a replayed file ends
  const double speaker_s = speaker_ ? speaker_->stalled_s() : 0.0;
  const double listener_limit = shared_config().sensor.reconnect_max_s + 5.0;
  // The control socket's handler may wait up to 10 s for main's answer to a typed command.
  const double control_s = control_ ? control_->stalled_s() : 0.0;
  if (tracking_beat_.age_s() > 2.0 || perception_beat_.age_s() > 30.0 || listener_s > listener_limit ||
      speaker_s > 10.0 || control_s > 15.0) {
    log::error("watchdog: a thread is stuck (tracking %.1f s, perception %.1f s, audio in %.1f s, audio out %.1f s, "
               "control socket %.1f s)",
               tracking_beat_.age_s(), perception_beat_.age_s(), listener_s, speaker_s, control_s);
    return;
  }
  notify_watchdog();
  last_watchdog_ = Clock::now();
}

void Daemon::handle(InboxItem item) {
  std::string reply_text;
  std::string* reply = item.reply ? &reply_text : nullptr;
  for (const voice::Action& a : dialogue_.handle(item.event)) execute(a, reply);
  if (item.event.kind == voice::Event::Kind::scan_result && scan_end_) {
    log::notice("timing: scan end to result spoken %.2f s",
                std::chrono::duration<double>(Clock::now() - *scan_end_).count());
    scan_end_.reset();
  }
  if (item.reply) {
    if (reply_text.empty()) reply_text = std::string("ok: ") + voice::state_name(dialogue_.state());
    item.reply->set_value(reply_text);
  }
}

void Daemon::speak(const std::string& text, voice::Priority priority, std::string* reply) {
  if (text.empty()) return;
  if (scan_end_ && !first_word_logged_) {
    log::notice("timing: scan end to first word %.2f s",
                std::chrono::duration<double>(Clock::now() - *scan_end_).count());
    first_word_logged_ = true;
  }
  log::notice("say: %s", text.c_str());
  if (transcript_) {
    std::fprintf(transcript_, "%.2f %s\n", now_s(), text.c_str());
    std::fflush(transcript_);
  }
  speaker_->say(text, priority);
  if (reply) *reply += (reply->empty() ? "" : "\n") + text;
}

void Daemon::execute(const voice::Action& a, std::string* reply) {
  using K = voice::Action::Kind;
  switch (a.kind) {
    case K::speak: speak(a.text, a.priority, reply); break;
    case K::earcon: speaker_->play(a.earcon); break;
    case K::stop_speech: speaker_->stop_all(); break;
    case K::listen_for_command: listener_->listen_for_command(); break;
    case K::listen_for_wake: listener_->listen_for_wake(); break;
    case K::start_scan:
    case K::stop_scan: {
      std::lock_guard lock(tracking_mutex_);
      scan_command_ = a.kind == K::start_scan ? ScanCommand::start
                      : a.value > 0           ? ScanCommand::stop_keep
                                              : ScanCommand::stop_discard;
      if (scan_command_ == ScanCommand::stop_keep) {
        scan_end_ = Clock::now();
        first_word_logged_ = false;
      }
      tracking_cv_.notify_all();
      break;
    }
    case K::run_query: {
      std::shared_ptr<const Scene> scene;
      TrackingSnapshot snap;
      {
        std::lock_guard lock(scene_mutex_);
        scene = scene_;
      }
      {
        std::lock_guard lock(tracking_mutex_);
        snap = snapshot_;
      }
      voice::Event answer = event(voice::Event::Kind::answer);
      if (!scene) {
        answer.text = voice::kNoSceneYet;
      } else if (a.command.kind == voice::CommandKind::more) {
        answer.text = speech_.more();
      } else if (a.command.kind == voice::CommandKind::repeat) {
        answer.text = speech_.repeat();
      } else {
        // Directions for where the wearer stands and looks now, not where the scan began.
        const Eigen::Isometry3d floor_from_camera =
            scene->segmentation.floor_from_map * snap.pose.world_from_sensor;
        const guidance::WearerPose pose = guidance::wearer_pose_from_camera(floor_from_camera);
        const auto wording = guidance::parse_wording(config_.guidance.wording);
        if (a.command.kind == voice::CommandKind::find) {
          if (!scene->recognised) {
            answer.text = "I cannot recognise objects now. Say obstacles for what is around you.";
          } else {
            const auto found = guidance::find_object(scene->model, pose, kClasses[size_t(a.command.class_index)].name);
            answer.text = speech_.say(guidance::describe(scene->model, found, wording));
            log::info("find %s: %s", std::string(kClasses[size_t(a.command.class_index)].name).c_str(),
                      guidance::to_json(scene->model, found).c_str());
          }
        } else {
          const auto report = guidance::avoid_obstacles(scene->model, pose, config_.guidance.range_m);
          answer.text = speech_.say(guidance::describe(scene->model, report, wording));
        }
      }
      for (const voice::Action& b : dialogue_.handle(answer)) execute(b, reply);
      break;
    }
    case K::set_range: {
      std::lock_guard lock(shared_mutex_);
      // The dialogue clamped and spoke this value already; the clamp here keeps the invariant.
      config_.guidance.range_m = std::clamp(a.value, settings::kObstacleRangeM.lo, settings::kObstacleRangeM.hi);
      log::notice("guidance: range %.1f m", config_.guidance.range_m);
      break;
    }
    case K::set_verbosity: {
      std::lock_guard lock(shared_mutex_);
      config_.guidance.verbosity = a.text;
      speech_.set_verbosity(guidance::parse_verbosity(a.text));
      break;
    }
    case K::change_volume: speaker_->set_volume(speaker_->volume() * a.value); break;
  }
}

// --- tracking thread ---------------------------------------------------------------------------

void Daemon::tracking_loop(std::stop_token stop) {
  std::unique_ptr<sensor::SensorThread> sensor;
  std::unique_ptr<tracking::Tracker> tracker;
  bool scanning = false;
  int coverage_count = 0;
  bool was_lost = false;
  DepthFrame frame;
  std::vector<ImuSample> imu;
  Eigen::Vector3d scan_origin = Eigen::Vector3d::Zero();
  auto fps_window_start = Clock::now();
  uint64_t fps_window_frames = 0;
  uint64_t frames_while_segmenting = 0;

  Config config = shared_config();
  auto open_sensor = [&] {
    const std::string uri = config.sensor.source;
    const bool realtime = !options_.replay.empty() && options_.replay_realtime;
    const sensor::CameraOptions camera = config.sensor.camera;
    sensor::SensorThreadOptions reading = sensor::thread_options(config.sensor);
    reading.lossless = !options_.replay.empty() && !options_.replay_realtime;  // --replay-fast
    sensor = std::make_unique<sensor::SensorThread>(
        [uri, realtime, camera] { return sensor::open_source(uri, realtime, camera); }, reading);
    sensor->start();
  };

  while (!stop.stop_requested()) {
    tracking_beat_.beat();
    ScanCommand command;
    {
      std::unique_lock lock(tracking_mutex_);
      if (!sensor) tracking_cv_.wait_for(lock, 100ms, [&] { return scan_command_ != ScanCommand::none || stop.stop_requested(); });
      command = std::exchange(scan_command_, ScanCommand::none);
    }
    if (command == ScanCommand::start) {
      config = shared_config();
      // A replayed recording plays again from its start; a live camera keeps streaming.
      if (!options_.replay.empty() || !sensor) {
        sensor.reset();
        open_sensor();
      }
      tracker = std::make_unique<tracking::Tracker>(config.tracking);
      scanning = true;
      coverage_count = 0;
      log::notice("scan: started (source %s)", config.sensor.source.c_str());
    } else if ((command == ScanCommand::stop_keep || command == ScanCommand::stop_discard) && scanning) {
      scanning = false;
      if (command == ScanCommand::stop_keep && tracker) {
        const auto t0 = Clock::now();
        tracker->close_loop();
        const auto t1 = Clock::now();
        MapJob job = map_job(*tracker);
        const auto t2 = Clock::now();
        auto ms = [](Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
        log::notice("scan: done, %zu frames, %d keyframes, %d loop closures, map %zu points, tracker %.0f MB "
                    "(%.0f ms to close: loop %.0f, map %.0f)",
                    job.trajectory.size(), tracker->keyframe_count(), tracker->loop_closures(), job.map.size(),
                    double(tracker->memory_bytes()) / (1 << 20), ms(t2 - t0), ms(t1 - t0), ms(t2 - t1));
        scan_origin = job.scan_origin;
        if (!perception_jobs_.push(std::move(job))) log::warn("perception: busy, scan dropped");
      } else {
        log::notice("scan: cancelled");
      }
    }
    if (!sensor) continue;

    while (auto ev = sensor->next_event(0ms)) {
      if (ev->kind == sensor::SensorEvent::Kind::end) {
        if (scanning) {
          // The recording holds nothing more: the scan is as complete as it will get.
          log::notice("scan: end of recording");
          voice::Event e = event(voice::Event::Kind::coverage);
          e.value = 1.0;
          inbox_.push({e, nullptr});
        }
      } else if (ev->kind == sensor::SensorEvent::Kind::fault) {
        log::error("camera: %s", ev->message.c_str());
        notices_.push("Camera problem: " + ev->message + ". Reconnecting.");
      } else {
        log::notice("camera: back");
        notices_.push("Camera is back.");
      }
    }

    const sensor::ReadStatus st = sensor->ring().pop(frame, imu, 100ms);
    if (st == sensor::ReadStatus::end) {
      if (!scanning) {
        sensor.reset();  // the recording is over and nothing is being scanned
      } else {
        // Drained: wait for main's stop (the coverage event above asked for it), not spin.
        std::unique_lock lock(tracking_mutex_);
        tracking_cv_.wait_for(lock, 100ms, [&] { return scan_command_ != ScanCommand::none; });
      }
      continue;
    }
    if (st != sensor::ReadStatus::frame || !tracker) continue;
    // While the worker segments the scan the wearer is waiting for its result: every third frame
    // (10 Hz, the IMU samples of the skipped ones kept for the next) keeps the pose current for
    // someone standing still, and leaves the worker the CPU.
    if (!scanning && perception_busy_ && ++frames_while_segmenting % 3 != 0) continue;
    const Pose pose = tracker->track(frame, imu);
    imu.clear();
    const tracking::Quality q = tracker->quality();
    const tracking::Coverage cov = tracker->coverage();
    ++fps_window_frames;
    const double window_s = std::chrono::duration<double>(Clock::now() - fps_window_start).count();
    {
      std::lock_guard lock(tracking_mutex_);
      snapshot_.active = true;
      snapshot_.pose = pose;
      snapshot_.quality = q;
      snapshot_.coverage = cov;
      ++snapshot_.frames;
      snapshot_.dropped = sensor->ring().stats().dropped;
      if (window_s >= 1.0) {
        snapshot_.fps = double(fps_window_frames) / window_s;
        fps_window_frames = 0;
        fps_window_start = Clock::now();
      }
    }
    if (q.lost != was_lost) {
      if (q.lost) log::warn("tracking: lost (inliers %.0f %%)", 100.0 * q.inlier_share);
      else log::notice("tracking: recovered");
      was_lost = q.lost;
    }
    if (scanning && cov.count() != coverage_count) {
      coverage_count = cov.count();
      voice::Event e = event(voice::Event::Kind::coverage);
      e.value = coverage_count / 12.0;
      inbox_.push({e, nullptr});
    }
  }
  // Stopped mid-scan (SIGTERM, shutdown): what the wearer scanned so far is kept, unsegmented.
  if (scanning && tracker) save_unprocessed(map_job(*tracker), "the daemon stopped during the scan");
}

// --- perception worker ---------------------------------------------------------------------------

// A box-shaped room, 4 x 5 x 2.5 m, with two boxes on its floor, sampled every 1.5 cm: more
// points than perception keeps (the downsampling runs too), a floor to find and objects to
// cluster and score.
PointCloud warm_up_room() {
  PointCloud room;
  auto face = [&](Eigen::Vector3f origin, Eigen::Vector3f u, Eigen::Vector3f v, std::array<uint8_t, 3> rgb) {
    const float step = 0.015f;
    for (float a = 0; a < u.norm(); a += step)
      for (float b = 0; b < v.norm(); b += step) {
        room.xyz.push_back(origin + a * u.normalized() + b * v.normalized());
        room.rgb.push_back(rgb);
      }
  };
  const Eigen::Vector3f x = Eigen::Vector3f::UnitX(), y = Eigen::Vector3f::UnitY(), z = Eigen::Vector3f::UnitZ();
  face({0, 0, 0}, 4 * x, 5 * y, {150, 120, 90});  // floor
  for (const auto& [o, u] : {std::pair{Eigen::Vector3f(0, 0, 0), 4 * x}, {Eigen::Vector3f(0, 5, 0), 4 * x},
                             {Eigen::Vector3f(0, 0, 0), 5 * y}, {Eigen::Vector3f(4, 0, 0), 5 * y}})
    face(o, u, 2.5f * z, {220, 220, 210});  // walls
  for (const Eigen::Vector3f& corner : {Eigen::Vector3f(1, 1, 0), Eigen::Vector3f(2.5f, 3, 0)}) {
    const Eigen::Vector3f size(0.8f, 0.6f, 0.75f);  // a table-sized box: its top and four sides
    face(corner + size.z() * z, size.x() * x, size.y() * y, {90, 60, 40});
    face(corner, size.x() * x, size.z() * z, {90, 60, 40});
    face(corner + size.y() * y, size.x() * x, size.z() * z, {90, 60, 40});
    face(corner, size.y() * y, size.z() * z, {90, 60, 40});
    face(corner + size.x() * x, size.y() * y, size.z() * z, {90, 60, 40});
  }
  return room;
}

// A process's first pass through perception is slower than the next ones (symbols bound, code
// paged in, working memory first touched). The daemon pays that
// on warm_up_room() when it starts (before its other threads, so that it takes no core from
// tracking) and when it loads a new model, so that the wearer's first scan does not.
void Daemon::warm_up(const nn::Model& model, const Config& config) {
  const auto t0 = Clock::now();
  try {
    const PointCloud room = warm_up_room();
    const perception::Segmentation seg = perception::segment(room, &model, config.perception);
    log::info("perception: warmed up on a built-in room (%zu points, %zu instances) in %.2f s", room.size(),
              seg.instances.size(), std::chrono::duration<double>(Clock::now() - t0).count());
  } catch (const std::exception& e) {
    log::warn("perception: warm-up failed (the first scan will take longer): %s", e.what());
  }
}

void Daemon::perception_loop(std::stop_token stop, std::shared_ptr<const nn::Model> warmed) {
  while (!stop.stop_requested()) {
    perception_beat_.beat();
    if (const auto model = this->model(); model && model != warmed) {  // reloaded (SIGHUP)
      warm_up(*model, shared_config());
      warmed = model;
      continue;
    }
    auto job = perception_jobs_.pop(100ms);
    if (!job) continue;
    perception_busy_ = true;
    voice::Event result = event(voice::Event::Kind::scan_result);
    try {
      auto scene = std::make_shared<Scene>();
      const Config config = shared_config();
      const auto model = this->model();
      // Gravity in the map frame: -z when the tracker aligned the map with the accelerometer,
      // else the first camera's +y (optical frames point y down; the wearer starts upright).
      const Eigen::Vector3d down =
          job->gravity_aligned || job->trajectory.empty()
              ? Eigen::Vector3d(0, 0, -1)
              : Eigen::Vector3d(job->trajectory.front().world_from_sensor.linear() * Eigen::Vector3d::UnitY());
      scene->segmentation = perception::segment(job->map, model.get(), config.perception, &down);
      scene->recognised = model != nullptr;
      const auto& seg = scene->segmentation;
      const auto t0 = Clock::now();
      // The model's own score thresholds (its metadata) unless the config overrides them.
      const guidance::Confidence confidence =
          model ? guidance::resolve_confidence(config.guidance, model->certain_thresholds(), model->maybe_thresholds())
                : guidance::Confidence();
      scene->model = guidance::build_scene(seg.cloud, seg.instances, seg.floor_from_map * job->scan_origin,
                                           config.guidance, confidence);
      const double scene_s = std::chrono::duration<double>(Clock::now() - t0).count();
      log::notice("perception: PRE %.3f s, BB %.3f s, CL %.3f s, S&P %.3f s, scene %.3f s; %zu instances",
                  seg.timing.pre_s, seg.timing.backbone_s, seg.timing.cluster_s, seg.timing.score_nms_s, scene_s,
                  seg.instances.size());
      for (const Instance& i : seg.instances)
        log::info("perception: %s score %.2f, %zu points", std::string(kClasses[size_t(i.class_index)].name).c_str(),
                  i.score, i.points.size());
      if (scene->recognised)  // what is certain, around where the wearer stands now
        result.text = "Scan done. " + guidance::summary_words(scene->model, wearer_at_end(seg, *job));
      else
        result.text = "Scan done. Say obstacles for what is around you.";
      {
        std::lock_guard lock(scene_mutex_);
        scene_ = scene;
      }
      // Speak first, save after: the wearer should not wait for the disk.
      inbox_.push({result, nullptr});
      save_scan(*scene, *job, config);
    } catch (const std::exception& e) {
      log::error("perception: %s", e.what());
      result.ok = false;
      result.text = "Sorry, I could not process the scan.";
      inbox_.push({result, nullptr});
    }
    perception_busy_ = false;
  }
  // A scan still queued at shutdown is saved as it is; the next start can segment it offline.
  while (auto job = perception_jobs_.try_pop()) save_unprocessed(*job, "the daemon stopped before segmenting it");
}

// One saved scan: cloud, trajectory and summary.json; `add` writes what the kind of scan adds
// to its folder and its summary. Failures are logged: a scan that cannot be saved must not
// stop the daemon, and the store keeps what it had (ScanStore writes atomically). A full disk
// affects the wearer, who is told (by main, through the notices).
std::optional<SavedScan> Daemon::store_scan(const PointCloud& cloud, const MapJob& job,
                                            const std::function<void(const std::string&, nlohmann::json&)>& add) {
  try {
    auto saved = store_->save([&](const std::string& dir) {
      write_ply(dir + "/cloud.ply", cloud);
      write_tum_trajectory(dir + "/trajectory.txt", job.trajectory);
      nlohmann::json j;
      j["points"] = cloud.size();
      j["frames"] = job.trajectory.size();
      add(dir, j);
      write_text_file_atomically(dir + "/summary.json", json_text(j, 2) + "\n");
    });
    if (saved.removed_for_space > 0) {
      log::warn("scans: storage full, %d oldest scans removed to save scan %d", saved.removed_for_space, saved.id);
      notices_.push("Storage full, oldest scans removed.");
    }
    return saved;
  } catch (const StorageFull& e) {
    log::error("scans: %s", e.what());
    notices_.push("Scan not saved: storage full.");
    return std::nullopt;
  } catch (const std::exception& e) {
    log::error("scans: %s", e.what());
    return std::nullopt;
  }
}

void Daemon::save_scan(Scene& scene, const MapJob& job, const Config& config) {
  const auto& seg = scene.segmentation;
  const auto saved = store_scan(seg.cloud, job, [&](const std::string& dir, nlohmann::json& j) {
    const Eigen::Isometry3d floor_from_start =
        seg.floor_from_map * (job.trajectory.empty() ? Eigen::Isometry3d::Identity()
                                                     : job.trajectory.front().world_from_sensor);
    const guidance::WearerPose start = guidance::wearer_pose_from_camera(floor_from_start);
    const auto report = guidance::avoid_obstacles(scene.model, start, config.guidance.range_m);
    guidance::write_top_view(dir + "/topview.png", scene.model, start, &report, nullptr);
    j["instances"] = nlohmann::json::array();
    for (const Instance& i : seg.instances)
      j["instances"].push_back({{"class", kClasses[size_t(i.class_index)].name}, {"score", i.score},
                                {"points", i.points.size()}});
    j["timing_s"] = {{"pre", seg.timing.pre_s}, {"backbone", seg.timing.backbone_s},
                     {"cluster", seg.timing.cluster_s}, {"score_nms", seg.timing.score_nms_s}};
    j["segmented"] = true;
    j["recognised"] = scene.recognised;
    j["obstacles"] = nlohmann::json::parse(guidance::to_json(scene.model, report));
    j["summary"] = nlohmann::json::parse(guidance::summary_json(scene.model, wearer_at_end(seg, job)));
  });
  if (!saved) return;
  scene.saved_id = saved->id;
  log::notice("scans: saved scan %d (%llu bytes) in %s", saved->id, (unsigned long long)saved->bytes, saved->dir.c_str());
}

void Daemon::save_unprocessed(const MapJob& job, const char* why) {
  const auto saved = store_scan(job.map, job, [&](const std::string&, nlohmann::json& j) {
    j["segmented"] = false;
    j["why"] = why;
  });
  if (saved) log::notice("scans: saved unsegmented scan %d (%zu points): %s", saved->id, job.map.size(), why);
}

// --- control socket ------------------------------------------------------------------------------

std::string Daemon::status_text() {
  TrackingSnapshot s;
  {
    std::lock_guard lock(tracking_mutex_);
    s = snapshot_;
  }
  std::shared_ptr<const Scene> scene;
  {
    std::lock_guard lock(scene_mutex_);
    scene = scene_;
  }
  nlohmann::json j;
  j["state"] = voice::state_name(state_.load());
  j["perception_busy"] = perception_busy_.load();
  const auto [rss, peak] = cli::process_memory();
  j["memory_mb"] = {{"resident", std::lround(rss)}, {"peak", std::lround(peak)}};
  j["frames"] = s.frames;
  j["fps"] = s.fps;
  j["dropped_frames"] = s.dropped;
  j["tracking"] = {{"lost", s.quality.lost}, {"inlier_share", s.quality.inlier_share},
                   {"residual_m", s.quality.residual_m}, {"coverage_sectors", s.coverage.count()}};
  {
    std::lock_guard lock(shared_mutex_);
    j["model"] = model_description_;
  }
  if (scene) {
    j["last_scene"] = {{"instances", scene->segmentation.instances.size()},
                       {"objects", class_list(scene->segmentation.instances)},
                       {"saved_scan", scene->saved_id}};
  }
  return json_text(j) + "\n";
}

std::string Daemon::control(const std::string& line) {
  std::string cmd = line;
  const auto space = cmd.find(' ');
  const std::string verb = cmd.substr(0, space);
  const std::string rest = space == std::string::npos ? "" : cmd.substr(space + 1);
  if (verb == "status") return status_text();
  if (verb == "scans") {
    std::string out;
    for (const SavedScan& s : store_->list()) out += strprintf("%d %s %llu\n", s.id, s.dir.c_str(), (unsigned long long)s.bytes);
    return out.empty() ? "no saved scans\n" : out;
  }
  if (verb == "export") {
    int id = 0;
    if (std::sscanf(rest.c_str(), "%d", &id) != 1) return "error: usage: export N\n";
    const auto s = store_->find(id);
    if (!s) return strprintf("error: no saved scan %d\n", id);
    std::string out;
    for (const auto& e : fs::directory_iterator(s->dir)) out += e.path().string() + "\n";
    return out;
  }
  // Everything else is a command for the dialogue, exactly as if it had been spoken.
  // "set verbosity brief" is the typed twin of saying "brief".
  std::string words = verb == "say" ? rest : line;
  if (verb == "set" && rest.rfind("verbosity ", 0) == 0) words = rest.substr(10);
  voice::Event e = event(voice::Event::Kind::command);
  e.command = voice::parse_command(words);
  if (e.command.kind == voice::CommandKind::unknown)
    return "error: unknown command '" + line + "' (try: status, scans, export N, say help)\n";
  auto reply = std::make_shared<std::promise<std::string>>();
  auto answer = reply->get_future();
  if (!inbox_.push({e, reply})) return "error: the daemon is busy\n";
  if (answer.wait_for(10s) != std::future_status::ready) return "error: no answer within 10 s\n";
  return answer.get() + "\n";
}

}  // namespace

int run_daemon(const DaemonOptions& options, DaemonSignals& signals) {
  // One arena for every thread. glibc gives an allocating thread another arena whenever its own
  // is locked, and each arena keeps its peak, so with two the resident size rose in random steps
  // of 15-25 MB until both had held a whole scan (scripts/soak.sh 200, the same scan each cycle:
  // 420.8 MB at cycle 10, 444.3 MB from cycle 75 on); with one it stays at a single scan's
  // high-water mark (200 cycles: 416.4 MB at cycle 10 and at 200). `hida bench daemon`, alternating
  // builds: scan end to result 0.46 and 0.56 s with one arena, 0.50 and 0.51 s with two.
  ::mallopt(M_ARENA_MAX, 1);
  // A scan's working memory (maps, clouds, network outputs: hundreds of MB) stays with the
  // process for the next scan. Handed back to the kernel after each scan (blocks of 1 MB and more
  // mmapped, malloc_trim after the scan), every scan paid a page fault per 4 kB of it: PRE 0.36
  // against 0.08 s, BB 0.70 against 0.30 s on a 207k-point map on this VM under load; `hida bench
  // daemon`, idle: scan end to result 0.92 against 0.58 s with the warm-up. Blocks below 32 MB
  // (glibc's largest threshold; fixed, not raised as blocks are freed) come from the heap and the
  // heap is not trimmed; the network keeps its own larger blocks (nn::Model). The resident size
  // stays at one scan's high-water mark instead of falling back between scans.
  ::mallopt(M_MMAP_THRESHOLD, 32 << 20);
  ::mallopt(M_TRIM_THRESHOLD, 1 << 30);
  Daemon d(options, signals);
  return d.run();
}

}  // namespace hida::daemon
