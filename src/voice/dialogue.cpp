// The dialogue state machine. Events in, actions out; time comes with the events.
//
//  state       event                 next        actions
//  ----------  --------------------  ----------  -------------------------------------------------
//  any         fault                 error       stop_scan(0) if scanning, earcon error, speak
//  any         wake (voice/button)   listening   stop_speech, earcon listening,
//                                                button: listen_for_command; remembers `resume`
//  listening   command (spoken)      per cmd     as a typed command in `resume` (below); unsure
//                                                (margin < confirm_margin, not stop):
//                                    confirming  ask it back ("Find the desk?")
//  listening   timeout               resume      listen_for_wake
//  confirming  speech_done           confirming  listen_for_answer (the question has been asked)
//  confirming  yes, button, the same command again
//                                    per cmd     the command asked back, in `resume`
//  confirming  no / timeout          resume      speak "cancelled", listen_for_wake
//  confirming  yes / no unsure       confirming  speak "say yes or no"
//  confirming  another command       per cmd     as in listening (typed: acted on)
//  confirming  coverage/result/answer            as in listening: `resume` takes them
//  listening   coverage/result/answer/speech_done/resume timeout
//                                    listening   handled as in `resume`; `resume` takes the result
//  any other   command (typed)       per cmd     start: earcon scan_start, start_scan -> scanning
//                                                stop: scanning/processing: stop_scan(0) -> idle|ready
//                                                      answering: stop_speech -> ready
//                                                find/obstacles/more: with a scene run_query ->
//                                                      answering; scanning/processing: "still
//                                                      scanning"; no scene: "say scan"
//                                                set range / set rate / brief / normal / detailed /
//                                                metres / feet / steps / louder / quieter / faster /
//                                                slower / repeat / help / unknown: act + speak, stay
//  scanning    coverage              scanning    "half way" once; all 12 sectors: stop_scan(1),
//                                    processing  earcon scan_done, speak "done"
//  scanning    timeout               scanning    no new sector for keep_turning_s: "keep turning"
//                                    processing  scan_max_s reached: stop_scan(1), earcon scan_done,
//                                                speak "time is up"
//  processing  scan_result ok        ready       speak summary
//  processing  scan_result failed    error       earcon error, speak failure
//  processing  timeout               error       earcon error, speak
//  answering   answer                answering   speak text with its priority, earcon more when
//                                                more waits (elsewhere: stale,
//                                                dropped; proactive warnings go to the Speaker)
//  answering   speech_done           ready
//  answering   timeout               ready
//  ready       timeout               idle        (scene kept)
//  error       timeout               ready|idle
#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "hida/core/error.hpp"
#include "hida/voice/voice.hpp"
#include "hida/wording/wording.hpp"

namespace hida::voice {
namespace {

constexpr double kNever = std::numeric_limits<double>::infinity();

Action act(Action::Kind kind) { return Action{kind}; }
Action earcon(Earcon e) {
  Action a{Action::Kind::earcon};
  a.earcon = e;
  return a;
}
Action value_action(Action::Kind kind, double v) {
  Action a{kind};
  a.value = v;
  return a;
}

}  // namespace

const char* state_name(State s) {
  switch (s) {
    case State::idle: return "idle";
    case State::listening: return "listening";
    case State::confirming: return "confirming";
    case State::scanning: return "scanning";
    case State::processing: return "processing";
    case State::ready: return "ready";
    case State::answering: return "answering";
    case State::error: return "error";
  }
  return "?";
}

const char* action_name(Action::Kind k) {
  switch (k) {
    case Action::Kind::speak: return "speak";
    case Action::Kind::earcon: return "earcon";
    case Action::Kind::stop_speech: return "stop_speech";
    case Action::Kind::stop_guiding: return "stop_guiding";
    case Action::Kind::listen_for_command: return "listen_for_command";
    case Action::Kind::listen_for_wake: return "listen_for_wake";
    case Action::Kind::listen_for_answer: return "listen_for_answer";
    case Action::Kind::start_scan: return "start_scan";
    case Action::Kind::stop_scan: return "stop_scan";
    case Action::Kind::run_query: return "run_query";
    case Action::Kind::set_range: return "set_range";
    case Action::Kind::set_verbosity: return "set_verbosity";
    case Action::Kind::set_units: return "set_units";
    case Action::Kind::change_volume: return "change_volume";
    case Action::Kind::set_rate: return "set_rate";
    case Action::Kind::change_rate: return "change_rate";
  }
  return "?";
}

Dialogue::Dialogue(DialogueOptions config) : config_(config) {}

double Dialogue::deadline() const {
  if (state_ == State::listening || state_ == State::confirming)
    return std::min(deadline_, resume_deadline_);
  return deadline_;
}

void Dialogue::speak(std::vector<Action>& out, std::string text, Priority p) {
  Action a{Action::Kind::speak};
  a.text = text;
  a.priority = p;
  out.push_back(std::move(a));
  last_spoken_ = std::move(text);
}

// Sets the deadline of entering state s at time t.
State Dialogue::enter(State s, double t) {
  switch (s) {
    case State::idle: deadline_ = kNever; break;
    case State::listening: deadline_ = t + config_.listen_timeout_s; break;
    case State::confirming: deadline_ = t + config_.confirm_timeout_s; break;
    case State::scanning:
      coverage_ = 0;
      coverage_progress_t_ = t;
      said_half_way_ = false;
      deadline_ = std::min(t + config_.keep_turning_s, t + config_.scan_max_s);
      scan_end_t_ = t + config_.scan_max_s;
      break;
    case State::processing: deadline_ = t + config_.processing_timeout_s; break;
    case State::ready: deadline_ = t + config_.ready_timeout_s; break;
    case State::answering: deadline_ = t + config_.answer_timeout_s; break;
    case State::error: deadline_ = t + config_.error_timeout_s; break;
  }
  return s;
}

std::vector<Action> Dialogue::handle(const Event& e) {
  std::vector<Action> out;
  using K = Event::Kind;
  if (e.kind == K::fault) {
    if (state_ == State::scanning || (state_ == State::listening && resume_ == State::scanning))
      out.push_back(value_action(Action::Kind::stop_scan, 0));
    out.push_back(earcon(Earcon::error));
    speak(out, e.text.empty() ? wording::kSomethingWentWrong : e.text);
    state_ = enter(State::error, e.t);
    return out;
  }
  if (e.kind == K::wake) {
    if (state_ == State::confirming && e.button) {  // the headset button answers yes
      Event yes = e;
      yes.kind = K::command;
      yes.command = {CommandKind::yes};
      on_answer(yes, out);
      return out;
    }
    out.push_back(act(Action::Kind::stop_speech));
    out.push_back(earcon(Earcon::listening));
    if (e.button) out.push_back(act(Action::Kind::listen_for_command));
    if (state_ != State::listening && state_ != State::confirming) {
      resume_ = state_;
      resume_deadline_ = deadline_;
    }
    state_ = enter(State::listening, e.t);
    return out;
  }
  if (state_ != State::listening && state_ != State::confirming) {
    state_ = step(state_, e, out);
    return out;
  }
  // Listening or confirming: commands and our own timeout end it; everything else belongs to
  // `resume_`.
  if (e.kind == K::command) {
    if (state_ == State::confirming) on_answer(e, out);
    else on_heard(e, out);
    return out;
  }
  if (state_ == State::confirming && e.kind == K::speech_done) {
    // The question has been asked: the answer is listened for from now on, so HIDA's own
    // voice asking "Find the desk?" is never taken for the wearer saying it.
    out.push_back(act(Action::Kind::listen_for_answer));
    deadline_ = e.t + config_.listen_timeout_s;
    return out;
  }
  if (e.kind == K::tick && e.t >= deadline_) {
    if (state_ == State::confirming) speak(out, wording::kCancelled);
    end_listening(out);
    state_ = step(state_, e, out);  // the resumed state may be due too
    return out;
  }
  // Background event: run the resumed state's row with its own deadline, stay listening.
  const double listen_deadline = deadline_;
  deadline_ = resume_deadline_;
  resume_ = step(resume_, e, out);
  resume_deadline_ = deadline_;
  deadline_ = listen_deadline;
  if (resume_ == State::error) {  // a failure ends listening: the wearer hears the error
    state_ = State::error;
    deadline_ = resume_deadline_;
  }
  return out;
}

void Dialogue::end_listening(std::vector<Action>& out) {
  out.push_back(act(Action::Kind::listen_for_wake));
  state_ = resume_;
  deadline_ = resume_deadline_;
}

bool Dialogue::needs_confirmation(const Event& e) const {
  const CommandKind k = e.command.kind;
  // "stop" is never asked back: stopping must be immediate, and a wrong stop costs a scan at
  // most. Nothing is known to ask about an unknown command.
  return e.kind == Event::Kind::command && e.spoken && e.margin < config_.confirm_margin &&
         k != CommandKind::stop && k != CommandKind::unknown && !command_words(e.command).empty();
}

void Dialogue::on_heard(const Event& e, std::vector<Action>& out) {
  if (needs_confirmation(e)) {
    ask(e, out);
    return;
  }
  state_ = on_command(resume_, e, out);
}

void Dialogue::ask(const Event& e, std::vector<Action>& out) {
  pending_ = e.command;
  speak(out, wording::question(command_words(e.command)));
  state_ = enter(State::confirming, e.t);
}

void Dialogue::on_answer(const Event& e, std::vector<Action>& out) {
  const CommandKind k = e.command.kind;
  const bool answer = k == CommandKind::yes || k == CommandKind::no;
  if (answer && needs_confirmation(e)) {
    speak(out, wording::kSayYesOrNo);
    deadline_ = e.t + config_.confirm_timeout_s;
    return;
  }
  if (k == CommandKind::no) {
    speak(out, wording::kCancelled);
    end_listening(out);
    return;
  }
  if (k == CommandKind::yes || (e.spoken && e.command == pending_)) {
    Event confirmed = e;
    confirmed.command = pending_;
    state_ = on_command(resume_, confirmed, out);
    return;
  }
  on_heard(e, out);  // another command: the wearer changed their mind
}

// The table for every state but listening (which handle() resolves first).
State Dialogue::step(State s, const Event& e, std::vector<Action>& out) {
  using K = Event::Kind;
  if (e.kind == K::command) return on_command(s, e, out);
  const bool due = e.kind == K::tick && e.t >= deadline_;
  switch (s) {
    case State::idle: return s;
    case State::scanning:
      if (e.kind == K::coverage) {
        if (e.value > coverage_ + 1e-9) {
          coverage_ = e.value;
          coverage_progress_t_ = e.t;
        }
        if (coverage_ >= 1.0 - 1e-9) {
          out.push_back(value_action(Action::Kind::stop_scan, 1));
          out.push_back(earcon(Earcon::scan_done));
          speak(out, wording::kScanCovered);
          return enter(State::processing, e.t);
        }
        if (coverage_ >= 0.5 && !said_half_way_) {
          said_half_way_ = true;
          speak(out, wording::kHalfWay);
        }
        deadline_ = std::min(coverage_progress_t_ + config_.keep_turning_s, scan_end_t_);
        return s;
      }
      if (!due) return s;
      if (e.t >= scan_end_t_) {  // said at once: the wearer may still be turning
        out.push_back(value_action(Action::Kind::stop_scan, 1));
        out.push_back(earcon(Earcon::scan_done));
        speak(out, wording::kTimeIsUp);
        return enter(State::processing, e.t);
      }
      speak(out, wording::kKeepTurning);
      coverage_progress_t_ = e.t;  // the next reminder after another keep_turning_s
      deadline_ = std::min(e.t + config_.keep_turning_s, scan_end_t_);
      return s;
    case State::processing:
      if (e.kind == K::scan_result) {
        if (e.ok) {
          has_scene_ = true;
          speak(out, e.text.empty() ? wording::kReady : e.text);
          return enter(State::ready, e.t);
        }
        out.push_back(earcon(Earcon::error));
        speak(out, e.text.empty() ? wording::kScanFailed : e.text);
        return enter(State::error, e.t);
      }
      if (due) {
        out.push_back(earcon(Earcon::error));
        speak(out, wording::kProcessingTooLong);
        return enter(State::error, e.t);
      }
      return s;
    case State::answering:
      if (e.kind == K::answer) {
        speak(out, e.text, e.priority);
        if (e.more) out.push_back(earcon(Earcon::more));  // after the words, in the same queue
        return s;
      }
      if (e.kind == K::speech_done || due) return enter(State::ready, e.t);
      return s;
    case State::ready: return due ? enter(State::idle, e.t) : s;
    case State::error: return due ? enter(has_scene_ ? State::ready : State::idle, e.t) : s;
    case State::listening:
    case State::confirming: break;  // resolved in handle()
  }
  return s;
}

// A command in state s (never listening): what a spoken command does after its wake, and what a
// typed one does directly.
State Dialogue::on_command(State s, const Event& e, std::vector<Action>& out) {
  const UserCommand& c = e.command;
  const bool busy = s == State::scanning || s == State::processing;
  switch (c.kind) {
    case CommandKind::start_scan:
      if (s == State::scanning) {
        speak(out, wording::kAlreadyScanning);
        return s;
      }
      if (s == State::processing) out.push_back(value_action(Action::Kind::stop_scan, 0));
      out.push_back(earcon(Earcon::scan_start));
      out.push_back(act(Action::Kind::start_scan));
      speak(out, wording::kScanning);
      return enter(State::scanning, e.t);
    case CommandKind::stop:
      if (busy) {
        out.push_back(value_action(Action::Kind::stop_scan, 0));
        speak(out, wording::kScanCancelled);
        return enter(has_scene_ ? State::ready : State::idle, e.t);
      }
      out.push_back(act(Action::Kind::stop_speech));
      out.push_back(act(Action::Kind::stop_guiding));
      return s == State::answering ? enter(State::ready, e.t) : s;
    case CommandKind::find:
    case CommandKind::obstacles:
    case CommandKind::more:
      if (busy) {
        speak(out, wording::kStillScanning);
        return s;
      }
      if (!has_scene_) {
        speak(out, wording::kNoSceneYet);
        return s;
      }
      {
        Action a{Action::Kind::run_query};
        a.command = c;
        out.push_back(a);
      }
      return enter(State::answering, e.t);
    case CommandKind::set_range: {
      // What is spoken is what is applied: a range outside the config's bounds is clamped and
      // the wearer hears the value used.
      const double applied =
          std::clamp(c.range_m, settings::kObstacleRangeM.lo, settings::kObstacleRangeM.hi);
      out.push_back(value_action(Action::Kind::set_range, applied));
      speak(out, wording::range_set(applied, c.range_m));
      return s;
    }
    case CommandKind::brief:
    case CommandKind::normal:
    case CommandKind::detailed: {
      Action a{Action::Kind::set_verbosity};
      a.text = command_name(c.kind);  // the verbosity's name: "brief", "normal", "detailed"
      out.push_back(a);
      speak(out, wording::verbosity_set(a.text));
      return s;
    }
    case CommandKind::metres:
    case CommandKind::feet:
    case CommandKind::steps: {
      Action a{Action::Kind::set_units};
      a.text = command_name(c.kind);  // the units' name: "metres", "feet", "steps"
      out.push_back(a);
      speak(out, wording::units_set(a.text));
      return s;
    }
    case CommandKind::faster:
    case CommandKind::slower:
      out.push_back(
          value_action(Action::Kind::change_rate, c.kind == CommandKind::faster ? 25 : -25));
      speak(out, c.kind == CommandKind::faster ? wording::kFaster : wording::kSlower);
      return s;
    case CommandKind::set_rate: {
      // As with the range: what is spoken is what is applied.
      const int applied = std::clamp(c.rate_wpm, kMinRateWpm, kMaxRateWpm);
      out.push_back(value_action(Action::Kind::set_rate, applied));
      speak(out, wording::rate_set(applied, c.rate_wpm));
      return s;
    }
    case CommandKind::louder:
    case CommandKind::quieter:
      out.push_back(
          value_action(Action::Kind::change_volume, c.kind == CommandKind::louder ? 1.25 : 0.8));
      speak(out, c.kind == CommandKind::louder ? wording::kLouder : wording::kQuieter);
      return s;
    case CommandKind::repeat:
      if (last_spoken_.empty()) {
        speak(out, wording::kNothingToRepeat);
      } else {
        Action a{Action::Kind::speak};
        a.text = last_spoken_;
        out.push_back(a);
      }
      return s;
    case CommandKind::help: speak(out, wording::help(config_.wake_phrase)); return s;
    case CommandKind::yes:
    case CommandKind::no: speak(out, wording::kNothingToAnswer); return s;
    case CommandKind::unknown: speak(out, wording::kSayHelp); return s;
  }
  return s;
}

}  // namespace hida::voice
