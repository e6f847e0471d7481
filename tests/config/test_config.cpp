#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "hida/config/config.hpp"
#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/wording/wording.hpp"

using namespace hida;

TEST(Config, ShippedFileParsesToTheDefaults) {
  const Config c = load_config(HIDA_SOURCE_DIR "/config/hida.yaml");
  const Config d;
  EXPECT_EQ(c.sensor.camera.width, d.sensor.camera.width);
  EXPECT_EQ(c.perception.model, d.perception.model);
  EXPECT_DOUBLE_EQ(c.guidance.range_m, d.guidance.range_m);
  EXPECT_EQ(c.voice.wake_phrase, d.voice.wake_phrase);
  EXPECT_EQ(c.daemon.log_level, d.daemon.log_level);
}

TEST(Config, EveryKeyIsDocumentedInTheShippedFile) {
  // Each key appears as "  name: value  # comment" under its "section:" line.
  const std::string text = read_text_file(HIDA_SOURCE_DIR "/config/hida.yaml");
  std::set<std::string> documented;
  std::string section;
  std::istringstream in(text);
  std::string line;
  const std::regex sec(R"(^([a-z_]+):\s*(#.*)?$)"), key(R"(^  ([a-z_]+):.*#\s*\S.*$)");
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_match(line, m, sec)) section = m[1];
    else if (std::regex_match(line, m, key)) documented.insert(section + "." + m[1].str());
  }
  for (const std::string& k : config_keys())
    EXPECT_TRUE(documented.count(k)) << k << " is not documented";
  EXPECT_EQ(documented.size(), config_keys().size());
}

TEST(Config, OverridesApply) {
  const Config c =
      parse_config("guidance:\n  range_m: 3.5\n  verbosity: brief\nsensor:\n  fps: 15\n", "t");
  EXPECT_DOUBLE_EQ(c.guidance.range_m, 3.5);
  EXPECT_EQ(c.guidance.verbosity, "brief");
  EXPECT_EQ(c.sensor.camera.fps, 15);
  EXPECT_EQ(c.sensor.camera.width, 640);
}

static std::string error_of(const std::string& yaml) {
  try {
    parse_config(yaml, "my.yaml");
  } catch (const Error& e) { return e.what(); }
  return "";
}

TEST(Config, UnknownKeysAndSectionsAreNamed) {
  const std::string e = error_of("tracking:\n  pyramid_level: 3\nsensr:\n  fps: 3\n");
  EXPECT_NE(e.find("my.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'tracking.pyramid_level'"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown section 'sensr'"), std::string::npos) << e;
}

TEST(Config, BadValuesAreNamedWithTheRange) {
  EXPECT_NE(error_of("sensor:\n  fps: fast\n")
                .find("sensor.fps: expected an integer in [1, 120], got 'fast'"),
            std::string::npos);
  EXPECT_NE(error_of("guidance:\n  range_m: -1\n").find("guidance.range_m"), std::string::npos);
  EXPECT_NE(error_of("guidance:\n  range_m: .nan\n").find("guidance.range_m"), std::string::npos);
  EXPECT_NE(error_of("guidance:\n  wording: sideways\n").find("expected one of clock, relative"),
            std::string::npos);
  EXPECT_NE(error_of("sensor: [1, 2]\n").find("section 'sensor' must be a mapping"),
            std::string::npos);
  EXPECT_NE(error_of("sensor:\n  fps: [30]\n").find("sensor.fps"), std::string::npos);
  EXPECT_NE(error_of("{{{").find("not valid YAML"), std::string::npos);
  // Found by fuzz_config: a key that is itself a mapping.
  EXPECT_NE(error_of("dd:\n{}:\n.-: -\n").find("my.yaml"), std::string::npos);
  EXPECT_NE(error_of("sensor:\n  [1]: 2\n").find("unknown key 'sensor.(not a name)'"),
            std::string::npos);
}

TEST(Config, DuplicateKeysAndEmptyPathsAreNamed) {
  EXPECT_NE(
      error_of("guidance:\n  range_m: 1\n  range_m: 5\n").find("duplicate key 'guidance.range_m'"),
      std::string::npos);
  EXPECT_NE(error_of("sensor:\n  fps: 5\nsensor:\n  fps: 6\n").find("duplicate section 'sensor'"),
            std::string::npos);
  EXPECT_NE(error_of("daemon:\n  state_dir: \"\"\n").find("daemon.state_dir: expected a path"),
            std::string::npos);
  EXPECT_NE(
      error_of("daemon:\n  control_socket: \"\"\n").find("daemon.control_socket: expected a path"),
      std::string::npos);
  EXPECT_NE(error_of("perception:\n  threads: 100000\n").find("[0, 256]"), std::string::npos);
}

TEST(Config, MissingFileIsAClearError) {
  EXPECT_THROW(load_config("/nonexistent/hida.yaml"), Error);
}

namespace {

// What the components are built from, as text: the sections each component takes as they are
// (tracking, perception, guidance, daemon) and what the voice and sensor settings are turned into
// (RecognizerOptions::from, DialogueOptions::from, thread_options). A key that changes none of it
// reaches nothing.
std::string built_from(const Config& c) {
  std::ostringstream o;
  const auto t = sensor::thread_options(c.sensor);
  o << c.sensor.source << ' ' << c.sensor.camera.width << ' ' << c.sensor.camera.height << ' '
    << c.sensor.camera.fps << ' ' << c.sensor.camera.disable_free_fall << ' ' << t.ring_capacity
    << ' ' << t.width << ' ' << t.height << ' ' << t.stall_timeout.count() << ' '
    << t.reconnect_max.count() << '\n';
  const auto& k = c.tracking;
  o << k.pyramid_levels << ' ' << k.icp_iterations << ' ' << k.max_depth_m << ' '
    << k.keyframe_translation_m << ' ' << k.keyframe_rotation_deg << ' ' << k.map_voxel_m << ' '
    << k.loss_timeout_s << '\n';
  const auto& p = c.perception;
  o << p.model << ' ' << p.preprocess.max_points << ' ' << p.preprocess.voxel_m << ' ' << p.threads
    << '\n';
  const auto& g = c.guidance;
  o << g.range_m << ' ' << g.body_width_m << ' ' << g.ankle_height_m << ' ' << g.head_height_m
    << ' ' << g.wording << ' ' << g.verbosity << ' ' << g.certain_thresholds.size() << ' '
    << g.maybe_thresholds.size() << '\n';
  const auto ph = wording::phrasing_of(g);  // what the answers are phrased with
  o << int(ph.directions) << ' ' << int(ph.units) << ' ' << ph.step_m << '\n';
  const auto rc = voice::RecognizerOptions::from(c.voice);
  const auto dc = voice::DialogueOptions::from(c.voice);
  o << rc.wake_phrase << ' ' << rc.wake_threshold << ' ' << rc.wake_check.value_or(1) << ' '
    << rc.command_timeout_s << ' ' << dc.listen_timeout_s << ' ' << dc.scan_max_s << ' '
    << dc.wake_phrase << ' ' << dc.confirm_margin << ' ' << c.voice.capture_device << ' '
    << c.voice.playback_device << ' ' << c.voice.button_device << ' ' << c.voice.volume << ' '
    << c.voice.speech_rate_wpm << '\n';
  const auto& d = c.daemon;
  o << d.state_dir << ' ' << d.control_socket << ' ' << d.max_saved_scans << ' '
    << d.max_saved_scans_mb << ' ' << d.keep_raw_scans << ' ' << d.log_level << '\n';
  return o.str();
}

// A valid value of `key` other than its current one.
bool change(settings::Key& key) {
  const std::string before = key.value_text();
  std::string scores = "[";
  for (int i = 0; i < kNumClasses; ++i) scores += i ? ", 0.5" : "0.5";
  scores += "]";
  for (const std::string v :
       {"1", "2", "3", "100", "5000", "0.5", "0.1", "-50", "1e-30", "false", "true", "relative",
        "brief", "feet", "info", "/tmp/hida-elsewhere", "some text", scores.c_str(), "[]"})
    if (key.assign(v).empty() && key.value_text() != before) return true;
  return false;
}

}  // namespace

TEST(Config, EveryKeyChangesWhatAComponentIsBuiltFrom) {
  const std::string defaults = built_from(Config{});
  for (const std::string& name : config_keys()) {
    Config c;
    for (settings::Section& s : config_sections(c))
      for (settings::Key& k : s.keys) {
        if (s.name + "." + k.name() == name) {
          ASSERT_TRUE(change(k)) << name << ": no other valid value found";
        }
      }
    EXPECT_NE(built_from(c), defaults) << name << " is read by nothing";
  }
}

TEST(Config, VoiceSettingsReachTheRecogniserAndTheDialogue) {
  // Each of these was once lost on the way: the dialogue's help named the default wake phrase,
  // the dialogue kept its own listen timeout, hidad dropped the wake check, and the scan
  // duration was read by nothing.
  const Config c = parse_config(
      "voice:\n  wake_phrase: hey hida\n  wake_check: -3\n  listen_timeout_s: 7\n"
      "  scan_duration_s: 12\n",
      "t");
  const auto rc = voice::RecognizerOptions::from(c.voice);
  const auto dc = voice::DialogueOptions::from(c.voice);
  EXPECT_EQ(rc.wake_phrase, "hey hida");
  EXPECT_EQ(rc.wake_check, std::optional<double>(-3));
  EXPECT_DOUBLE_EQ(rc.command_timeout_s, 7);
  EXPECT_EQ(dc.wake_phrase, "hey hida");
  EXPECT_DOUBLE_EQ(dc.listen_timeout_s, 7);
  EXPECT_DOUBLE_EQ(dc.scan_max_s, 12);
  voice::Dialogue dialogue(dc);
  voice::Event help{voice::Event::Kind::command};
  help.command = voice::parse_command("help");
  std::string said;
  for (const voice::Action& a : dialogue.handle(help)) said += a.text;
  EXPECT_NE(said.find("Say hey hida"), std::string::npos) << said;
}

TEST(Config, AFailedParseChangesNothing) {
  Config c;
  std::vector<settings::Section> sections = config_sections(c);
  EXPECT_THROW(settings::parse_sections("sensor:\n  fps: 15\n  width: -3\n", "t", sections), Error);
  EXPECT_EQ(c.sensor.camera.fps, Config{}.sensor.camera.fps);
}
