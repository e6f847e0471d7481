// Recognition through the real decoder: the real recording with its own grammar, synthesised
// commands with HIDA's grammar, and the wake phrase in a stream.
#include <gtest/gtest.h>

#include <fstream>
#include <limits>
#include <sstream>

#include "shared_data.hpp"
#include "hida/core/error.hpp"
#include "hida/voice/voice.hpp"

using namespace hida::voice;

namespace {

const std::string kDir = std::string(HIDA_SHARED_DIR) + "/data/speech_cmusphinx";

RecognizerOptions defaults() { return RecognizerOptions::from(Settings{}); }

std::vector<Recognition> run(Recognizer& rec, const Audio& a) {
  std::vector<Recognition> out;
  for (size_t i = 0; i < a.samples.size(); i += 320) {
    auto r = rec.feed({a.samples.data() + i, std::min<size_t>(320, a.samples.size() - i)});
    out.insert(out.end(), r.begin(), r.end());
  }
  auto r = rec.finish();
  out.insert(out.end(), r.begin(), r.end());
  return out;
}

// Speech at 16 kHz with pauses and a 25 dB noise floor (digital silence hurts the decoder).
Audio speech(const std::string& text, SpeechStyle style = {}) {
  Audio s = resample(synthesize(text, style), kCaptureRate);
  Audio a;
  a.samples.assign(8000, 0);
  a.samples.insert(a.samples.end(), s.samples.begin(), s.samples.end());
  a.samples.resize(a.samples.size() + 12000, 0);
  add_noise(a, 25, 3);
  return a;
}

// The wake phrase said clearly: these tests check the pipeline; detection rates over voices and
// speeds are what `hida bench voice` measures.
const SpeechStyle kClear{"en-us", 150, 50};

}  // namespace

TEST(Recognizer, RealRecordingWithItsGrammar) {
  HIDA_REQUIRE_SHARED_DATA("speech_cmusphinx");
  std::ifstream g(kDir + "/goforward.gram");
  std::stringstream ss;
  ss << g.rdbuf();
  RecognizerOptions rc = defaults();
  rc.grammar = ss.str();
  Recognizer rec(rc);
  rec.set_mode(Recognizer::Mode::command);
  auto ev = run(rec, read_audio(kDir + "/goforward.raw"));
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, Recognition::Kind::command);
  EXPECT_EQ(ev[0].words, "go forward ten meters");
  EXPECT_GT(ev[0].time_s, 1.5);
  EXPECT_LT(ev[0].time_s, 2.9);
}

TEST(Recognizer, SynthesisedCommandsThroughTheGrammar) {
  Recognizer rec(defaults());
  const std::vector<std::pair<std::string, SpeechStyle>> cases{
      {"find the couch", {"en-us", 175, 50}}, {"set range three meters", {"en-us+f2", 160, 50}},
      {"where can i go", {"en", 190, 50}},    {"start", {"en-us+m3", 175, 50}},
      {"quieter", {"en-us", 150, 50}},
  };
  for (const auto& [text, style] : cases) {
    rec.set_mode(Recognizer::Mode::command);
    auto ev = run(rec, speech(text, style));
    ASSERT_FALSE(ev.empty()) << text;
    EXPECT_EQ(ev[0].kind, Recognition::Kind::command) << text;
    EXPECT_EQ(parse_command(ev[0].words), parse_command(text))
        << text << " heard as " << ev[0].words;
    EXPECT_EQ(rec.mode(), Recognizer::Mode::wake);  // back to the wake phrase after a command
  }
}

// A headset that mutes or drops out delivers exact zeros; a file's pauses are zeros too. Without
// dither in the front end, clean "help" in digital silence was heard as "detailed".
TEST(Recognizer, CommandsInDigitalSilence) {
  Recognizer rec(defaults());
  for (const auto& [text, style] : std::vector<std::pair<std::string, SpeechStyle>>{
           {"help", kClear}, {"help", {"en-us+f2", 190, 50}}, {"find the door", kClear}}) {
    Audio a;
    a.samples.assign(8000, 0);
    const Audio s = resample(synthesize(text, style), kCaptureRate);
    a.samples.insert(a.samples.end(), s.samples.begin(), s.samples.end());
    a.samples.resize(a.samples.size() + 12000, 0);
    rec.set_mode(Recognizer::Mode::command);
    auto ev = run(rec, a);
    ASSERT_FALSE(ev.empty()) << text;
    EXPECT_EQ(parse_command(ev[0].words), parse_command(text))
        << text << " heard as " << ev[0].words;
  }
}

TEST(Recognizer, WakeThenCommandInOneStream) {
  Recognizer rec(defaults());
  const std::string wake = defaults().wake_phrase;
  Audio a = speech("good morning");  // warms the decoder's cepstral mean, as live audio does
  const Audio w = speech(wake, kClear);
  a.samples.insert(a.samples.end(), w.samples.begin(), w.samples.end());
  const Audio b = speech("find the chair");
  a.samples.insert(a.samples.end(), b.samples.begin(), b.samples.end());
  auto ev = run(rec, a);
  ASSERT_GE(ev.size(), 2u);
  EXPECT_EQ(ev[0].kind, Recognition::Kind::wake);
  EXPECT_GT(ev[0].time_s, 1.5);
  EXPECT_EQ(ev[1].kind, Recognition::Kind::command);
  EXPECT_EQ(parse_command(ev[1].words), parse_command("find the chair"));
  EXPECT_GT(ev[1].time_s, ev[0].time_s);
}

TEST(Recognizer, NoWakeInRealSpeech) {
  HIDA_REQUIRE_SHARED_DATA("speech_cmusphinx");
  Recognizer rec(defaults());
  for (const char* f : {"/numbers.raw", "/something.raw", "/goforward.raw"})
    for (const auto& r : run(rec, read_audio(kDir + f)))
      EXPECT_NE(r.kind, Recognition::Kind::wake) << f;
}

// The spotter runs at a threshold that also fires on look-alike speech; the wake check is what
// keeps those from waking the headset, and it must not cost the phrase itself.
TEST(Recognizer, WakeCheckDropsLookAlikesKeepsThePhrase) {
  HIDA_REQUIRE_SHARED_DATA("speech_cmusphinx");
  RecognizerOptions unchecked = defaults();
  unchecked.wake_threshold = 1e-40;  // more sensitive than the default
  unchecked.wake_check = -std::numeric_limits<double>::infinity();
  RecognizerOptions checked = unchecked;
  checked.wake_check = -2.5;  // measured on the bench's tune split
  Audio talk;
  for (const char* f : {"/numbers.raw", "/something.raw", "/goforward.raw"}) {
    Audio a = read_audio(kDir + f);
    add_noise(a, 10, 5);
    talk.samples.insert(talk.samples.end(), a.samples.begin(), a.samples.end());
  }
  for (const char* s : {"okay, he did a good job", "okay, he dared"}) {
    const Audio a = speech(s);
    talk.samples.insert(talk.samples.end(), a.samples.begin(), a.samples.end());
  }
  auto wakes = [&](const RecognizerOptions& rc, const Audio& a,
                   std::vector<double>* checks = nullptr) {
    Recognizer rec(rc);
    int n = 0;
    for (size_t i = 0; i < a.samples.size(); i += 320)
      for (const auto& r :
           rec.feed({a.samples.data() + i, std::min<size_t>(320, a.samples.size() - i)}))
        if (r.kind == Recognition::Kind::wake) {
          ++n;
          if (checks) checks->push_back(r.check);
          rec.set_mode(Recognizer::Mode::wake);
        }
    return n;
  };
  std::vector<double> look_alike_checks;
  EXPECT_GT(wakes(unchecked, talk, &look_alike_checks), 0)
      << "the spotter alone should fire on this";
  EXPECT_EQ(wakes(checked, talk), 0);
  for (double c : look_alike_checks) EXPECT_LT(c, *checked.wake_check);
  // The phrase said clearly, with the default threshold: the check keeps the wakes (how many of
  // all voices' wakes it keeps is measured by hida bench voice).
  RecognizerOptions spotter = defaults();
  spotter.wake_check.reset();
  RecognizerOptions spotter_checked = spotter;
  spotter_checked.wake_check = checked.wake_check;
  int spotted = 0;
  for (const SpeechStyle& style : {kClear, SpeechStyle{"en-us+f2", 160, 50}}) {
    Audio a = speech("good morning");
    const Audio w = speech(checked.wake_phrase, style);
    a.samples.insert(a.samples.end(), w.samples.begin(), w.samples.end());
    const int n = wakes(spotter, a);
    EXPECT_EQ(wakes(spotter_checked, a), n) << style.voice;
    spotted += n;
  }
  EXPECT_EQ(spotted, 2);
}

TEST(Recognizer, WakeWithoutCommandTimesOut) {
  RecognizerOptions rc = defaults();
  rc.command_timeout_s = 1.0;
  Recognizer rec(rc);
  Audio a = speech("good morning");
  const Audio w = speech(rc.wake_phrase, kClear);
  a.samples.insert(a.samples.end(), w.samples.begin(), w.samples.end());
  a.samples.resize(a.samples.size() + 3 * kCaptureRate, 0);
  add_noise(a, 40, 9);
  auto ev = run(rec, a);
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].kind, Recognition::Kind::wake);
  EXPECT_EQ(ev[1].kind, Recognition::Kind::no_command);
  EXPECT_NEAR(ev[1].time_s - ev[0].time_s, 1.0, 0.3);
  EXPECT_EQ(rec.mode(), Recognizer::Mode::wake);
}

TEST(Recognizer, BadConfigurationIsAnError) {
  RecognizerOptions rc = defaults();
  rc.wake_phrase = "zxqv";
  EXPECT_THROW(Recognizer{rc}, hida::Error);
  rc = defaults();
  rc.grammar = "#JSGF V1.0;\ngrammar x;\npublic <a> = blorptastic;\n";
  EXPECT_THROW(Recognizer{rc}, hida::Error);
  rc = defaults();
  rc.model_dir = "/nonexistent";
  EXPECT_THROW(Recognizer{rc}, hida::Error);
}

TEST(Recognizer, ConfiguredWakeCheckOffOrThreshold) {
  Settings s;
  EXPECT_FALSE(RecognizerOptions::from(s).wake_check.has_value());
  s.wake_check = -100;
  EXPECT_FALSE(RecognizerOptions::from(s).wake_check.has_value());
  s.wake_check = -2.5;
  EXPECT_EQ(RecognizerOptions::from(s).wake_check, std::optional<double>(-2.5));
}
