// The dialogue state machine: every row of the transition table in src/voice/dialogue.cpp and
// every timeout, driven by events with explicit times.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "hida/voice/voice.hpp"

using namespace hida::voice;
using K = Action::Kind;

namespace {

Event ev(Event::Kind k, double t) { return Event{k, t}; }
Event wake(double t, bool button = false) {
  Event e{Event::Kind::wake, t};
  e.button = button;
  return e;
}
Event cmd(const char* text, double t, bool spoken = false) {
  Event e{Event::Kind::command, t};
  e.command = parse_command(text);
  e.spoken = spoken;
  return e;
}
Event coverage(double v, double t) {
  Event e{Event::Kind::coverage, t};
  e.value = v;
  return e;
}
Event result(bool ok, double t, std::string text = "") {
  Event e{Event::Kind::scan_result, t};
  e.ok = ok;
  e.text = std::move(text);
  return e;
}
Event answer(std::string text, double t, Priority p = Priority::normal) {
  Event e{Event::Kind::answer, t};
  e.text = std::move(text);
  e.priority = p;
  return e;
}
Event tick(double t) { return ev(Event::Kind::tick, t); }

bool has(const std::vector<Action>& a, K k) {
  return std::any_of(a.begin(), a.end(), [&](const Action& x) { return x.kind == k; });
}
const Action* find(const std::vector<Action>& a, K k) {
  auto it = std::find_if(a.begin(), a.end(), [&](const Action& x) { return x.kind == k; });
  return it == a.end() ? nullptr : &*it;
}
std::string spoken(const std::vector<Action>& a) {
  const Action* s = find(a, K::speak);
  return s ? s->text : "";
}

// A dialogue with a finished scan, in ready at t = 10.
Dialogue ready_dialogue() {
  Dialogue d;
  d.handle(cmd("start", 0));
  d.handle(coverage(1.0, 5));
  d.handle(result(true, 10, "Three chairs and a table."));
  EXPECT_EQ(d.state(), State::ready);
  return d;
}

}  // namespace

TEST(Dialogue, StartsIdleAndWaitsForNothing) {
  Dialogue d;
  EXPECT_EQ(d.state(), State::idle);
  EXPECT_TRUE(std::isinf(d.deadline()));
  EXPECT_TRUE(d.handle(tick(1e6)).empty());
  EXPECT_EQ(d.state(), State::idle);
}

TEST(Dialogue, WakeStopsSpeechPlaysEarconAndListens) {
  Dialogue d;
  auto a = d.handle(wake(1));
  EXPECT_EQ(d.state(), State::listening);
  ASSERT_GE(a.size(), 2u);
  EXPECT_EQ(a[0].kind, K::stop_speech);  // barge-in first
  EXPECT_EQ(a[1].kind, K::earcon);
  EXPECT_EQ(a[1].earcon, Earcon::listening);
  EXPECT_FALSE(has(a, K::listen_for_command));  // the recogniser switched by itself
}

TEST(Dialogue, ButtonWakeTellsTheRecogniserToListen) {
  Dialogue d;
  auto a = d.handle(wake(1, true));
  EXPECT_EQ(d.state(), State::listening);
  EXPECT_TRUE(has(a, K::listen_for_command));
}

TEST(Dialogue, ListeningTimesOutBackToWhereItWas) {
  DialogueOptions c;
  c.listen_timeout_s = 5;
  Dialogue d(c);
  d.handle(wake(1));
  EXPECT_DOUBLE_EQ(d.deadline(), 6);
  EXPECT_TRUE(d.handle(tick(5.9)).empty());
  EXPECT_EQ(d.state(), State::listening);
  auto a = d.handle(tick(6.0));
  EXPECT_EQ(d.state(), State::idle);
  EXPECT_TRUE(has(a, K::listen_for_wake));
}

TEST(Dialogue, StartScansWithEarconAndGuidance) {
  Dialogue d;
  d.handle(wake(0));
  auto a = d.handle(cmd("start", 1, true));
  EXPECT_EQ(d.state(), State::scanning);
  ASSERT_NE(find(a, K::earcon), nullptr);
  EXPECT_EQ(find(a, K::earcon)->earcon, Earcon::scan_start);
  EXPECT_TRUE(has(a, K::start_scan));
  EXPECT_NE(spoken(a).find("Turn"), std::string::npos);
  // Again while scanning: nothing restarts.
  auto b = d.handle(cmd("scan", 2));
  EXPECT_FALSE(has(b, K::start_scan));
  EXPECT_EQ(d.state(), State::scanning);
}

TEST(Dialogue, CoverageGuidanceHalfWayOnceThenDone) {
  Dialogue d;
  d.handle(cmd("start", 0));
  EXPECT_TRUE(d.handle(coverage(0.25, 1)).empty());
  EXPECT_EQ(spoken(d.handle(coverage(0.5, 2))), "Half way.");
  EXPECT_TRUE(d.handle(coverage(0.6, 3)).empty());  // said once only
  auto a = d.handle(coverage(1.0, 4));
  EXPECT_EQ(d.state(), State::processing);
  ASSERT_NE(find(a, K::stop_scan), nullptr);
  EXPECT_EQ(find(a, K::stop_scan)->value, 1);  // keep and process the map
  EXPECT_EQ(find(a, K::earcon)->earcon, Earcon::scan_done);
  EXPECT_NE(spoken(a).find("Done"), std::string::npos);
}

TEST(Dialogue, ScanningSaysKeepTurningWhenCoverageStalls) {
  DialogueOptions c;
  c.keep_turning_s = 4;
  c.scan_max_s = 20;
  Dialogue d(c);
  d.handle(cmd("start", 0));
  d.handle(coverage(0.2, 1));
  EXPECT_TRUE(d.handle(tick(4.9)).empty());  // progress at 1 s: due at 5 s
  EXPECT_EQ(spoken(d.handle(tick(5))), "Keep turning.");
  EXPECT_TRUE(d.handle(tick(8.9)).empty());
  EXPECT_EQ(spoken(d.handle(tick(9))), "Keep turning.");  // every keep_turning_s
  EXPECT_EQ(d.state(), State::scanning);
}

TEST(Dialogue, ScanningTimesOutIntoProcessing) {
  DialogueOptions c;
  c.keep_turning_s = 100;
  c.scan_max_s = 20;
  Dialogue d(c);
  d.handle(cmd("start", 0));
  EXPECT_DOUBLE_EQ(d.deadline(), 20);
  auto a = d.handle(tick(20));
  EXPECT_EQ(d.state(), State::processing);
  EXPECT_EQ(find(a, K::stop_scan)->value, 1);
  EXPECT_EQ(find(a, K::earcon)->earcon, Earcon::scan_done);
  EXPECT_EQ(spoken(a), "Time is up. Thinking.");  // at once, not only when the result is ready
}

TEST(Dialogue, ProcessingResultLeadsToReadyWithSummary) {
  Dialogue d;
  d.handle(cmd("start", 0));
  d.handle(coverage(1.0, 5));
  auto a = d.handle(result(true, 8, "Three chairs and a table."));
  EXPECT_EQ(d.state(), State::ready);
  EXPECT_EQ(spoken(a), "Three chairs and a table.");
  EXPECT_TRUE(d.has_scene());
}

TEST(Dialogue, ProcessingFailureAndTimeoutAreErrors) {
  DialogueOptions c;
  c.processing_timeout_s = 30;
  c.error_timeout_s = 3;
  Dialogue d(c);
  d.handle(cmd("start", 0));
  d.handle(coverage(1.0, 5));
  auto a = d.handle(result(false, 6));
  EXPECT_EQ(d.state(), State::error);
  EXPECT_EQ(find(a, K::earcon)->earcon, Earcon::error);
  EXPECT_FALSE(spoken(a).empty());
  d.handle(tick(9));
  EXPECT_EQ(d.state(), State::idle);  // no scene: error times out to idle

  Dialogue e(c);
  e.handle(cmd("start", 0));
  e.handle(coverage(1.0, 5));
  EXPECT_TRUE(e.handle(tick(34.9)).empty());
  auto b = e.handle(tick(35));
  EXPECT_EQ(e.state(), State::error);
  EXPECT_EQ(find(b, K::earcon)->earcon, Earcon::error);
}

TEST(Dialogue, ErrorTimesOutToReadyWhenAScanExists) {
  Dialogue d = ready_dialogue();
  d.handle(Event{Event::Kind::fault, 11, {}, false, false, 0, true, "Camera lost."});
  EXPECT_EQ(d.state(), State::error);
  d.handle(tick(11 + DialogueOptions{}.error_timeout_s));
  EXPECT_EQ(d.state(), State::ready);
}

TEST(Dialogue, FaultWhileScanningDiscardsTheScan) {
  Dialogue d;
  d.handle(cmd("start", 0));
  Event f{Event::Kind::fault, 2};
  f.text = "The camera stopped.";
  auto a = d.handle(f);
  EXPECT_EQ(d.state(), State::error);
  ASSERT_NE(find(a, K::stop_scan), nullptr);
  EXPECT_EQ(find(a, K::stop_scan)->value, 0);
  EXPECT_EQ(spoken(a), "The camera stopped.");
}

TEST(Dialogue, QueriesNeedAScene) {
  Dialogue d;
  for (const char* q : {"find the chair", "obstacles", "more"}) {
    auto a = d.handle(cmd(q, 1));
    EXPECT_FALSE(has(a, K::run_query)) << q;
    // It tells the wearer the word that starts a scan.
    const std::string said = spoken(a);
    const size_t say = said.find("Say ");
    ASSERT_NE(say, std::string::npos) << said;
    const std::string word = said.substr(say + 4, said.find_first_of(" .", say + 4) - say - 4);
    EXPECT_EQ(parse_command(word).kind, CommandKind::start_scan) << said;
    EXPECT_EQ(d.state(), State::idle);
  }
  d.handle(cmd("start", 2));
  auto a = d.handle(cmd("find the chair", 3));
  EXPECT_FALSE(has(a, K::run_query));
  EXPECT_EQ(d.state(), State::scanning);
}

TEST(Dialogue, QueryAnswerSpeechDoneBackToReady) {
  Dialogue d = ready_dialogue();
  auto a = d.handle(cmd("find the couch", 11));
  EXPECT_EQ(d.state(), State::answering);
  ASSERT_NE(find(a, K::run_query), nullptr);
  EXPECT_EQ(find(a, K::run_query)->command, parse_command("find the sofa"));
  auto b = d.handle(answer("The sofa is at two o'clock, three meters.", 11.1, Priority::urgent));
  EXPECT_EQ(spoken(b), "The sofa is at two o'clock, three meters.");
  EXPECT_EQ(find(b, K::speak)->priority, Priority::urgent);
  EXPECT_FALSE(has(b, K::earcon));  // the whole answer was said
  d.handle(ev(Event::Kind::speech_done, 13));
  EXPECT_EQ(d.state(), State::ready);
  // repeat says the last thing again
  EXPECT_EQ(spoken(d.handle(cmd("repeat", 14))), "The sofa is at two o'clock, three meters.");
}

// An answer cut at the word budget ends with the "more" earcon, after its words.
TEST(Dialogue, AnAnswerWithMoreWaitingEndsWithTheMoreEarcon) {
  Dialogue d = ready_dialogue();
  d.handle(cmd("obstacles", 11));
  Event cut = answer("Free at two o'clock.", 11.1);
  cut.more = true;
  const auto a = d.handle(cut);
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].kind, K::speak);
  EXPECT_EQ(a[1].kind, K::earcon);
  EXPECT_EQ(a[1].earcon, Earcon::more);
}

TEST(Dialogue, AnsweringTimesOut) {
  DialogueOptions c;
  c.answer_timeout_s = 20;
  Dialogue d = ready_dialogue();
  d.handle(cmd("obstacles", 11));
  EXPECT_EQ(d.state(), State::answering);
  d.handle(tick(30.9));
  EXPECT_EQ(d.state(), State::answering);
  d.handle(tick(31));
  EXPECT_EQ(d.state(), State::ready);
}

TEST(Dialogue, ReadyTimesOutToIdleKeepingTheScene) {
  Dialogue d = ready_dialogue();
  d.handle(tick(10 + DialogueOptions{}.ready_timeout_s));
  EXPECT_EQ(d.state(), State::idle);
  EXPECT_TRUE(d.has_scene());
  EXPECT_TRUE(has(d.handle(cmd("obstacles", 1000)), K::run_query));
}

TEST(Dialogue, StopCancelsScanProcessingAndSpeech) {
  Dialogue d;
  d.handle(cmd("start", 0));
  auto a = d.handle(cmd("stop", 1));
  EXPECT_EQ(d.state(), State::idle);
  EXPECT_EQ(find(a, K::stop_scan)->value, 0);

  d.handle(cmd("start", 2));
  d.handle(coverage(1.0, 3));
  EXPECT_EQ(d.state(), State::processing);
  d.handle(cmd("cancel", 4));
  EXPECT_EQ(d.state(), State::idle);

  Dialogue r = ready_dialogue();
  r.handle(cmd("obstacles", 11));
  auto b = r.handle(cmd("stop", 12));
  EXPECT_TRUE(has(b, K::stop_speech));
  EXPECT_TRUE(has(b, K::stop_guiding));  // and the beacon after a find
  EXPECT_EQ(r.state(), State::ready);
  // A wake only interrupts: the beacon goes on after the wearer has spoken.
  EXPECT_FALSE(has(r.handle(wake(13)), K::stop_guiding));
}

TEST(Dialogue, SettingsActAndConfirm) {
  Dialogue d;
  auto r = d.handle(cmd("set range three meters", 1));
  EXPECT_EQ(find(r, K::set_range)->value, 3);
  EXPECT_EQ(spoken(r), "Range 3 metres.");
  // Typed values below the shortest range are clamped, and the value applied is the one spoken.
  auto near = d.handle(cmd("set range 0.1", 1));
  EXPECT_EQ(find(near, K::set_range)->value, hida::settings::kObstacleRangeM.lo);
  EXPECT_EQ(spoken(near), "Range 0.3 metres, the nearest range I use.");
  EXPECT_EQ(find(d.handle(cmd("brief", 2)), K::set_verbosity)->text, "brief");
  EXPECT_EQ(find(d.handle(cmd("detailed", 3)), K::set_verbosity)->text, "detailed");
  EXPECT_EQ(find(d.handle(cmd("normal", 3.5)), K::set_verbosity)->text, "normal");
  const auto feet = d.handle(cmd("in feet", 3.55));
  EXPECT_EQ(find(feet, K::set_units)->text, "feet");
  EXPECT_EQ(spoken(feet), "Distances in feet.");
  EXPECT_EQ(find(d.handle(cmd("set units steps", 3.56)), K::set_units)->text, "steps");
  EXPECT_EQ(find(d.handle(cmd("in meters", 3.57)), K::set_units)->text, "metres");
  EXPECT_EQ(spoken(d.handle(cmd("set units parsecs", 3.58))), "Say help.");
  EXPECT_EQ(find(d.handle(cmd("faster", 3.6)), K::change_rate)->value, 25);
  EXPECT_EQ(find(d.handle(cmd("slower", 3.7)), K::change_rate)->value, -25);
  // A typed rate outside espeak-ng's range is clamped, and the wearer hears the rate applied.
  const auto fast = d.handle(cmd("set rate 9999", 3.8));
  EXPECT_EQ(find(fast, K::set_rate)->value, kMaxRateWpm);
  EXPECT_EQ(spoken(fast), "Rate 450 words a minute, the nearest rate I use.");
  EXPECT_EQ(spoken(d.handle(cmd("set rate 200", 3.9))), "Rate 200 words a minute.");
  EXPECT_GT(find(d.handle(cmd("louder", 4)), K::change_volume)->value, 1);
  EXPECT_LT(find(d.handle(cmd("quieter", 5)), K::change_volume)->value, 1);
  EXPECT_NE(spoken(d.handle(cmd("help", 6))).find("find"), std::string::npos);
  EXPECT_EQ(spoken(d.handle(cmd("sing a song", 7))), "Say help.");
  EXPECT_EQ(d.state(), State::idle);  // none of these changes the state
}

TEST(Dialogue, RepeatWithNothingSaid) {
  Dialogue d;
  EXPECT_EQ(spoken(d.handle(cmd("repeat", 1))), "Nothing to repeat.");
}

TEST(Dialogue, SpokenAndTypedTwinsGiveIdenticalActions) {
  for (const auto& phrase : command_phrases()) {
    for (bool with_scene : {false, true}) {
      Dialogue typed = with_scene ? ready_dialogue() : Dialogue{};
      Dialogue voice = with_scene ? ready_dialogue() : Dialogue{};
      auto wake_actions = voice.handle(wake(20));
      EXPECT_FALSE(wake_actions.empty());
      auto a = typed.handle(cmd(phrase.c_str(), 21, false));
      auto b = voice.handle(cmd(phrase.c_str(), 21, true));
      EXPECT_EQ(a, b) << phrase;
      EXPECT_EQ(typed.state(), voice.state()) << phrase;
    }
  }
}

TEST(Dialogue, BargeInDuringAnswerResumesToReady) {
  Dialogue d = ready_dialogue();
  d.handle(cmd("obstacles", 11));
  d.handle(answer("A chair at twelve o'clock.", 11.2));
  auto a = d.handle(wake(12));
  EXPECT_EQ(a[0].kind, K::stop_speech);
  EXPECT_EQ(d.state(), State::listening);
  EXPECT_EQ(d.resume_state(), State::answering);
  d.handle(ev(Event::Kind::speech_done, 12.05));  // the cut speech reports done
  EXPECT_EQ(d.state(), State::listening);
  EXPECT_EQ(d.resume_state(), State::ready);
  EXPECT_TRUE(has(d.handle(cmd("find the door", 13, true)), K::run_query));
  EXPECT_EQ(d.state(), State::answering);
}

TEST(Dialogue, ScanKeepsRunningWhileListening) {
  DialogueOptions c;
  c.listen_timeout_s = 5;
  c.keep_turning_s = 100;
  c.scan_max_s = 20;
  Dialogue d(c);
  d.handle(cmd("start", 0));
  d.handle(wake(1));
  EXPECT_EQ(d.resume_state(), State::scanning);
  auto h = d.handle(coverage(0.5, 2));
  EXPECT_EQ(spoken(h), "Half way.");
  d.handle(coverage(1.0, 3));  // completes underneath
  EXPECT_EQ(d.state(), State::listening);
  EXPECT_EQ(d.resume_state(), State::processing);
  d.handle(result(true, 4));
  EXPECT_EQ(d.resume_state(), State::ready);
  d.handle(tick(6));  // listening times out
  EXPECT_EQ(d.state(), State::ready);
  EXPECT_TRUE(d.has_scene());
}

TEST(Dialogue, ResumedDeadlineFiresWhileListening) {
  DialogueOptions c;
  c.listen_timeout_s = 5;
  c.keep_turning_s = 100;
  c.scan_max_s = 3;
  Dialogue d(c);
  d.handle(cmd("start", 0));
  d.handle(wake(1));
  EXPECT_DOUBLE_EQ(d.deadline(), 3);
  auto a = d.handle(tick(3));
  EXPECT_TRUE(has(a, K::stop_scan));
  EXPECT_EQ(d.state(), State::listening);
  EXPECT_EQ(d.resume_state(), State::processing);
  d.handle(Event{Event::Kind::fault, 4});  // a fault ends listening
  EXPECT_EQ(d.state(), State::error);
}

TEST(Dialogue, StartDuringProcessingRestarts) {
  Dialogue d;
  d.handle(cmd("start", 0));
  d.handle(coverage(1.0, 1));
  auto a = d.handle(cmd("start", 2));
  EXPECT_EQ(find(a, K::stop_scan)->value, 0);
  EXPECT_TRUE(has(a, K::start_scan));
  EXPECT_EQ(d.state(), State::scanning);
}

TEST(Dialogue, EveryStateHasANameAndEveryWaitingStateATimeout) {
  DialogueOptions c;
  for (State s : {State::idle, State::listening, State::scanning, State::processing, State::ready,
                  State::answering, State::error})
    EXPECT_STRNE(state_name(s), "?");
  Dialogue d = ready_dialogue();
  EXPECT_FALSE(std::isinf(d.deadline()));  // ready
  d.handle(cmd("obstacles", 11));
  EXPECT_FALSE(std::isinf(d.deadline()));  // answering
  d.handle(wake(12));
  EXPECT_FALSE(std::isinf(d.deadline()));  // listening
}

// ---- confirmation: a spoken command heard with a small rival margin is asked back

namespace {

Event unsure(const char* text, double t) {
  Event e = cmd(text, t, true);
  e.margin = DialogueOptions{}.confirm_margin - 10;
  return e;
}

// Ready, woken at 11, and "find the chair" heard unsure at 12.
Dialogue asked_find_chair(std::vector<Action>* asked = nullptr) {
  Dialogue d = ready_dialogue();
  d.handle(wake(11));
  auto a = d.handle(unsure("find the chair", 12));
  if (asked) *asked = a;
  return d;
}

}  // namespace

TEST(Dialogue, AnUnsureCommandIsAskedBackNotActedOn) {
  std::vector<Action> a;
  Dialogue d = asked_find_chair(&a);
  EXPECT_EQ(d.state(), State::confirming);
  EXPECT_EQ(spoken(a), "Find the chair?");
  EXPECT_FALSE(has(a, K::run_query));
  // The answer is listened for once the question has been said, not while HIDA says it.
  EXPECT_FALSE(has(a, K::listen_for_answer));
  EXPECT_TRUE(has(d.handle(ev(Event::Kind::speech_done, 13)), K::listen_for_answer));
}

TEST(Dialogue, YesActsOnTheCommandAskedBack) {
  Dialogue d = asked_find_chair();
  d.handle(ev(Event::Kind::speech_done, 13));
  auto a = d.handle(cmd("yes", 14, true));
  const Action* q = find(a, K::run_query);
  ASSERT_NE(q, nullptr);
  EXPECT_EQ(q->command, parse_command("find the chair"));
  EXPECT_EQ(d.state(), State::answering);
}

TEST(Dialogue, NoAndSilenceCancelAndReturnToTheStateBefore) {
  Dialogue d = asked_find_chair();
  auto a = d.handle(cmd("no", 14, true));
  EXPECT_EQ(spoken(a), "Cancelled.");
  EXPECT_TRUE(has(a, K::listen_for_wake));
  EXPECT_FALSE(has(a, K::run_query));
  EXPECT_EQ(d.state(), State::ready);

  Dialogue quiet = asked_find_chair();
  quiet.handle(ev(Event::Kind::speech_done, 13));
  EXPECT_TRUE(quiet.handle(tick(13 + DialogueOptions{}.listen_timeout_s - 0.1)).empty());
  a = quiet.handle(tick(13 + DialogueOptions{}.listen_timeout_s));
  EXPECT_EQ(spoken(a), "Cancelled.");
  EXPECT_EQ(quiet.state(), State::ready);
}

TEST(Dialogue, SayingTheCommandAgainOrTheButtonConfirmsIt) {
  Dialogue again = asked_find_chair();
  EXPECT_TRUE(has(again.handle(unsure("find the chair", 14)), K::run_query));

  Dialogue button = asked_find_chair();
  EXPECT_TRUE(has(button.handle(wake(14, true)), K::run_query));
}

TEST(Dialogue, AnotherCommandReplacesTheQuestion) {
  Dialogue d = asked_find_chair();
  // Sure of the new one: acted on.
  EXPECT_TRUE(has(d.handle(cmd("find the door", 14, true)), K::run_query));
  // Unsure of it: that one is asked back instead.
  Dialogue e = asked_find_chair();
  EXPECT_EQ(spoken(e.handle(unsure("find the door", 14))), "Find the door?");
  EXPECT_EQ(spoken(e.handle(cmd("yes", 15, true))), "");
  EXPECT_EQ(e.state(), State::answering);
}

TEST(Dialogue, AnUnsureAnswerIsAskedAgain) {
  Dialogue d = asked_find_chair();
  auto a = d.handle(unsure("yes", 14));
  EXPECT_EQ(spoken(a), "Say yes or no.");
  EXPECT_FALSE(has(a, K::run_query));
  EXPECT_EQ(d.state(), State::confirming);
}

TEST(Dialogue, StopAndTypedCommandsAreNeverAskedBack) {
  Dialogue d;
  d.handle(cmd("start", 0));
  d.handle(wake(1));
  Event stop = unsure("stop", 2);
  stop.margin = -1000;
  EXPECT_TRUE(has(d.handle(stop), K::stop_scan));

  Dialogue r = ready_dialogue();
  Event typed = cmd("find the chair", 11);
  typed.margin = -1000;  // a typed command's words are what was meant
  EXPECT_TRUE(has(r.handle(typed), K::run_query));
  EXPECT_EQ(spoken(r.handle(cmd("yes", 12))), "Nothing to answer.");
}

TEST(Dialogue, AScanGoesOnWhileAQuestionWaits) {
  Dialogue d;
  d.handle(cmd("start", 0));
  d.handle(wake(1));
  d.handle(unsure("louder", 2));
  ASSERT_EQ(d.state(), State::confirming);
  auto a = d.handle(coverage(1.0, 3));  // the scan, resumed underneath, completes
  EXPECT_TRUE(has(a, K::stop_scan));
  EXPECT_EQ(d.state(), State::confirming);
  a = d.handle(cmd("yes", 4, true));
  EXPECT_TRUE(has(a, K::change_volume));
  EXPECT_EQ(d.state(), State::processing);
}
