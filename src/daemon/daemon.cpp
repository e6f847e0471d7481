// hidad's composition root: builds the threads of docs/ARCHITECTURE.md and wires them around the
// dialogue state machine.
//
//   sensor thread (in TrackingThread) --FrameRing--> tracking thread --coverage, pose--> main
//   tracking thread --map (queue of 1)--> PerceptionWorker --scene, result--> main
//   audio-in thread (Listener) --wake/command--> main;  main --speech--> audio-out (Speaker)
//   control socket thread --text commands--> main (entering where spoken commands do)
//
// The main thread owns the Dialogue; every other thread talks to it through one bounded inbox
// and reads shared state only through small mutex-protected snapshots.
#include <numbers>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <future>
#include <mutex>

#include "allocator.hpp"
#include "answers.hpp"
#include "audio_io.hpp"
#include "daemon_root.hpp"
#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "hida/core/log.hpp"
#include "preferences.hpp"

namespace hida::daemon {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

Config Daemon::read_config() const {
  Config c = options_.config_path.empty() ? Config{} : hida::load_config(options_.config_path);
  if (!options_.state_dir.empty()) c.daemon.state_dir = options_.state_dir;
  if (!options_.control_socket.empty()) c.daemon.control_socket = options_.control_socket;
  if (!options_.replay.empty()) c.sensor.source = options_.replay;
  apply_preferences(c, preferences_path(c.daemon));
  return c;
}

void Daemon::apply_config(const Config& c) {
  log::set_level(log::parse_level(c.daemon.log_level));
  speech_.set_verbosity(wording::parse_verbosity(c.guidance.verbosity));
  std::lock_guard lock(shared_mutex_);
  config_ = c;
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
      loaded = load_model(c.perception);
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
  SpeechOutput output = open_speech_output(options_.audio_out, config_.voice.playback_device);
  transcript_ = output.transcript;
  voice::SpeechStyle style;
  style.rate_wpm = config_.voice.speech_rate_wpm;
  speaker_ = std::make_unique<voice::Speaker>(std::move(output.sink), style, config_.voice.volume);
  speaker_->set_on_idle([this] { inbox_.push({event(voice::Event::Kind::speech_done), nullptr}); });

  listener_ = std::make_unique<voice::Listener>(
      audio_input(options_.audio_in, config_.voice.capture_device),
      voice::RecognizerOptions::from(config_.voice),
      [this](const voice::Recognition& r) {
        if (r.kind == voice::Recognition::Kind::wake) {
          log::notice("voice: wake word (score %.1f)", r.score);
          inbox_.push({event(voice::Event::Kind::wake), nullptr});
        } else if (r.kind == voice::Recognition::Kind::command) {
          log::notice("voice: command '%s' (score %.1f, margin %.1f)", r.words.c_str(), r.score,
                      r.margin);
          voice::Event e = event(voice::Event::Kind::command);
          e.command = voice::parse_command(r.words);
          e.spoken = true;
          e.margin = r.margin;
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
  archive_ = std::make_unique<ScanArchive>(config_.daemon,
                                           [this](const std::string& s) { notices_.push(s); });
  try {
    set_model(load_model(config_.perception));
  } catch (const std::exception& e) {
    set_model({nullptr, std::string("none: ") + e.what()});
    log::error("perception: cannot load the model, obstacles only: %s", e.what());
  }
  // Before the other threads start, so that it takes no core from tracking.
  if (model_) warm_up(*model_, config_.perception);
  start_threads();
  start_voice();
  fs::create_directories(fs::path(config_.daemon.control_socket).parent_path());
  control_ = std::make_unique<ControlServer>(config_.daemon.control_socket,
                                             [this](const std::string& l) { return control(l); });
  log::notice("hidad: ready (model: %s, state: %s, socket: %s)", model_description_.c_str(),
              config_.daemon.state_dir.c_str(), config_.daemon.control_socket.c_str());
  if (!model_) speak(wording::kNoModel, voice::Priority::normal, nullptr);
  notify_ready();
  notify_status("idle");

  voice::State last_state = dialogue_.state();
  int last_saved_scan = 0;
  while (!signals_.terminate) {
    if (signals_.reload.exchange(false)) reload();
    const double longest = beacon_.active() ? Beacon::kUpdateS : 0.1;
    const double wait = std::clamp(dialogue_.deadline() - now_s(), 0.0, longest);
    if (auto item = inbox_.pop(std::chrono::milliseconds(int(wait * 1000) + 1)))
      handle(std::move(*item));
    handle({event(voice::Event::Kind::tick), nullptr});
    update_beacon();
    while (auto notice = notices_.try_pop()) speak(*notice, voice::Priority::urgent, nullptr);
    state_ = dialogue_.state();
    if (dialogue_.state() != last_state) {
      log::notice("dialogue: %s -> %s", voice::state_name(last_state),
                  voice::state_name(dialogue_.state()));
      notify_status(voice::state_name(dialogue_.state()));
      publish({{"event", "state"}, {"state", voice::state_name(dialogue_.state())}});
      last_state = dialogue_.state();
    }
    if (const int id = perception_->saved_scan(); id != last_saved_scan) {
      publish({{"event", "scan_saved"}, {"id", id}});
      last_saved_scan = id;
    }
    feed_watchdog();
    if (options_.exit_when_done && replay_finished()) {
      log::notice("hidad: replay finished");
      break;
    }
  }
  end_beacon("hidad stopping");
  notify_stopping();
  log::notice("hidad: stopping");
  control_.reset();
  listener_.reset();
  button_.reset();
  inbox_.close();
  tracking_.reset();    // a scan still running is saved unsegmented
  perception_.reset();  // so is a map still queued
  if (speaker_) speaker_->wait_idle(1500ms);
  speaker_.reset();  // flushes speech.wav
  if (transcript_) std::fclose(transcript_);
  return 0;
}

void Daemon::start_threads() {
  PerceptionWorker::Hooks perception;
  perception.config = [this] { return shared_config(); };
  perception.model = [this] { return model(); };
  perception.result = [this](bool ok, const std::string& text) {
    voice::Event e = event(voice::Event::Kind::scan_result);
    e.ok = ok;
    e.text = text;
    inbox_.push({e, nullptr});
  };
  perception_ = std::make_unique<PerceptionWorker>(*archive_, std::move(perception), model_);

  TrackingThread::Hooks tracking;
  tracking.config = [this] { return shared_config(); };
  tracking.coverage = [this](double coverage) {
    voice::Event e = event(voice::Event::Kind::coverage);
    e.value = coverage;
    inbox_.push({e, nullptr});
  };
  tracking.notice = [this](const std::string& notice) { notices_.push(notice); };
  tracking.map_done = [this](MapJob&& job) { return perception_->submit(std::move(job)); };
  tracking.perception_busy = [this] { return perception_->busy(); };
  tracking_ = std::make_unique<TrackingThread>(options_, *archive_, std::move(tracking));
}

bool Daemon::replay_finished() {
  using voice::State;
  const State s = dialogue_.state();
  return audio_in_ended_ && (s == State::idle || s == State::ready) && !perception_->busy() &&
         speaker_->idle() && inbox_.size() == 0;
}

void Daemon::feed_watchdog() {
  const double interval = watchdog_interval_s();
  if (interval <= 0 || Clock::now() - last_watchdog_ < std::chrono::duration<double>(interval / 2))
    return;
  // A thread that stopped beating (stuck, or died) starves the watchdog and systemd restarts us.
  // The perception worker may be busy for seconds on a big map; allow it more. Audio in sleeps
  // up to its reconnect back-off between attempts; audio out only counts while it plays.
  const double listener_s =
      listener_ && !audio_in_ended_ ? listener_->stalled_s() : 0.0;  // a replayed file ends
  const double speaker_s = speaker_ ? speaker_->stalled_s() : 0.0;
  const double listener_limit = shared_config().sensor.reconnect_max_s + 5.0;
  // The control socket's handler may wait up to 10 s for main's answer to a typed command.
  const double control_s = control_ ? control_->stalled_s() : 0.0;
  if (tracking_->stalled_s() > 2.0 || perception_->stalled_s() > 30.0 ||
      listener_s > listener_limit || speaker_s > 10.0 || control_s > 15.0) {
    log::error(
        "watchdog: a thread is stuck (tracking %.1f s, perception %.1f s, audio in %.1f s, audio out %.1f s, "
        "control socket %.1f s)",
        tracking_->stalled_s(), perception_->stalled_s(), listener_s, speaker_s, control_s);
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
  publish({{"event", "say"}, {"text", text}});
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
    case K::stop_guiding: end_beacon("stopped"); break;
    case K::listen_for_command: listener_->listen_for_command(); break;
    case K::listen_for_wake: listener_->listen_for_wake(); break;
    case K::listen_for_answer: listener_->listen_for_answer(); break;
    case K::start_scan:
      end_beacon("a new scan");  // the scene it points into is about to be replaced
      tracking_->command(ScanCommand::start);
      break;
    case K::stop_scan:
      tracking_->command(a.value > 0 ? ScanCommand::stop_keep : ScanCommand::stop_discard);
      if (a.value > 0) {
        scan_end_ = Clock::now();
        first_word_logged_ = false;
      }
      break;
    case K::run_query: answer_query(a, reply); break;
    case K::set_range:
    case K::set_verbosity:
    case K::set_units:
    case K::change_volume:
    case K::set_rate:
    case K::change_rate: {
      std::lock_guard lock(shared_mutex_);
      if (a.kind == K::set_range) {
        // The dialogue clamped and spoke this value already; the clamp here keeps the invariant.
        config_.guidance.range_m =
            std::clamp(a.value, settings::kObstacleRangeM.lo, settings::kObstacleRangeM.hi);
        log::notice("guidance: range %.1f m", config_.guidance.range_m);
      } else if (a.kind == K::set_verbosity) {
        config_.guidance.verbosity = a.text;
        speech_.set_verbosity(wording::parse_verbosity(a.text));
      } else if (a.kind == K::set_units) {
        config_.guidance.units = a.text;  // the dialogue names only units guidance knows
      } else if (a.kind == K::change_volume) {
        speaker_->set_volume(speaker_->volume() * a.value);
        config_.voice.volume = speaker_->volume();
      } else {
        speaker_->set_rate(a.kind == K::set_rate ? int(a.value) : speaker_->rate() + int(a.value));
        config_.voice.speech_rate_wpm = speaker_->rate();
      }
      save_preferences(config_, preferences_path(config_.daemon));
      break;
    }
  }
}

void Daemon::answer_query(const voice::Action& a, std::string* reply) {
  voice::Event answer = event(voice::Event::Kind::answer);
  const std::shared_ptr<const Scene> scene = perception_->scene();
  const log::ScanScope scope(scene ? scene->scan : 0);
  const Answer said =
      answer_command(scene.get(), tracking_->snapshot().pose, a.command, config_.guidance, speech_);
  answer.text = said.words;
  answer.more = speech_.has_more();
  using voice::CommandKind;
  if (a.command.kind == CommandKind::find || a.command.kind == CommandKind::obstacles)
    end_beacon("a new question");  // the old target is not what the wearer wants now
  if (said.found >= 0) {
    beacon_.start(scene, said.found, now_s());
    log::notice("beacon: toward the %s", beacon_.target().c_str());
  }
  if (scene && (said.obstacles || said.find)) save_answer_view(*scene, said);
  for (const voice::Action& b : dialogue_.handle(answer)) execute(b, reply);
}

void Daemon::update_beacon() {
  const Beacon::Update u = beacon_.update(tracking_->snapshot(), now_s());
  using Kind = Beacon::Update::Kind;
  if (u.kind == Kind::none) return;
  if (u.kind == Kind::lost) {
    end_beacon("tracking lost");
    publish({{"event", "beacon"}, {"state", "lost"}});
    speak(wording::kBeaconLost, voice::Priority::urgent, nullptr);
    return;
  }
  publish({{"event", "beacon"},
           {"state", u.kind == Kind::reached ? "reached" : "on"},
           {"class", beacon_.target()},
           {"bearing_deg", std::round(u.cue.bearing_rad * 1800 / std::numbers::pi) / 10},
           {"distance_m", std::round(u.cue.distance_m * 100) / 100},
           {"pan", std::round(u.cue.pan * 100) / 100}});
  if (u.kind == Kind::reached) {
    end_beacon("reached");
    speak(wording::beacon_reached(beacon_.target()), voice::Priority::urgent, nullptr);
    return;
  }
  speaker_->set_beacon(u.cue.pan, u.cue.interval_s);
}

void Daemon::save_answer_view(const Scene& scene, const Answer& answer) {
  const std::optional<int> id = perception_->saved_id(&scene);
  const std::optional<SavedScan> saved = id ? archive_->find(*id) : std::nullopt;
  if (!saved) return;  // not saved (yet, or for lack of space): nowhere to put it
  const std::string what =
      answer.find ? "find-" + std::string(answer.find->asked_class >= 0
                                              ? kClasses[size_t(answer.find->asked_class)].name
                                              : "unknown")
                  : "obstacles";
  std::string file =
      strprintf("%s/answer-%d-%s.png", saved->dir.c_str(), ++answer_views_, what.c_str());
  std::replace(file.begin() + long(saved->dir.size()), file.end(), ' ', '-');
  try {
    guidance::write_top_view(file, scene.model, answer.pose,
                             answer.obstacles ? &*answer.obstacles : nullptr,
                             answer.find ? &*answer.find : nullptr);
    log::info("scans: %s", file.c_str());
  } catch (const std::exception& e) { log::warn("scans: answer view not saved: %s", e.what()); }
}

// Also after update() has stopped it (reached, lost): the journal gets one line per beacon.
void Daemon::end_beacon(const char* why) {
  speaker_->stop_beacon();
  if (beacon_.updates() == 0 && !beacon_.active()) return;  // none running, or already logged
  log::notice("beacon: toward the %s ended (%s): %d updates, %.1f Hz", beacon_.target().c_str(),
              why, beacon_.updates(), beacon_.rate_hz(now_s()));
  beacon_.reset();
}

StatusView Daemon::status_view() const {
  StatusView v;
  v.state = state_.load();
  v.perception_busy = perception_->busy();
  v.tracking = tracking_->snapshot();
  v.scene = perception_->scene();
  v.saved_scan = perception_->saved_scan();
  std::lock_guard lock(shared_mutex_);
  v.model = model_description_;
  return v;
}

std::string Daemon::control(const std::string& line) {
  ControlHandlers h;
  h.status = [this] { return status_view(); };
  h.archive = archive_.get();
  h.command = [this](const voice::UserCommand& command) -> std::string {
    voice::Event e = event(voice::Event::Kind::command);
    e.command = command;
    auto reply = std::make_shared<std::promise<std::string>>();
    auto answer = reply->get_future();
    // The inbox holds the only reference: an item dropped from a full inbox breaks the promise,
    // and the client hears at once that the daemon is busy.
    if (!inbox_.push({e, std::move(reply)})) return "error: the daemon is stopping";
    if (answer.wait_for(10s) != std::future_status::ready) return "error: no answer within 10 s";
    try {
      return answer.get();
    } catch (const std::future_error&) { return "error: the daemon is busy"; }
  };
  return control_reply(line, h);
}

int run_daemon(const DaemonOptions& options, DaemonSignals& signals) {
  tune_allocator_for_scans();
  Daemon d(options, signals);
  return d.run();
}

}  // namespace hida::daemon
