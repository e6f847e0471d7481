#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>

#include "hida/core/config.hpp"
#include "hida/core/error.hpp"
#include "hida/core/files.hpp"

using namespace hida;

TEST(Config, ShippedFileParsesToTheDefaults) {
  const Config c = load_config(HIDA_SOURCE_DIR "/config/hida.yaml");
  const Config d;
  EXPECT_EQ(c.sensor.width, d.sensor.width);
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
  for (const std::string& k : config_keys()) EXPECT_TRUE(documented.count(k)) << k << " is not documented";
  EXPECT_EQ(documented.size(), config_keys().size());
}

TEST(Config, OverridesApply) {
  const Config c = parse_config("guidance:\n  range_m: 3.5\n  verbosity: brief\nsensor:\n  fps: 15\n", "t");
  EXPECT_DOUBLE_EQ(c.guidance.range_m, 3.5);
  EXPECT_EQ(c.guidance.verbosity, "brief");
  EXPECT_EQ(c.sensor.fps, 15);
  EXPECT_EQ(c.sensor.width, 640);
}

static std::string error_of(const std::string& yaml) {
  try {
    parse_config(yaml, "my.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Config, UnknownKeysAndSectionsAreNamed) {
  const std::string e = error_of("tracking:\n  pyramid_level: 3\nsensr:\n  fps: 3\n");
  EXPECT_NE(e.find("my.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'tracking.pyramid_level'"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown section 'sensr'"), std::string::npos) << e;
}

TEST(Config, BadValuesAreNamedWithTheRange) {
  EXPECT_NE(error_of("sensor:\n  fps: fast\n").find("sensor.fps: expected an integer in [1, 120], got 'fast'"),
            std::string::npos);
  EXPECT_NE(error_of("guidance:\n  range_m: -1\n").find("guidance.range_m"), std::string::npos);
  EXPECT_NE(error_of("guidance:\n  range_m: .nan\n").find("guidance.range_m"), std::string::npos);
  EXPECT_NE(error_of("guidance:\n  wording: sideways\n").find("expected one of clock, relative"),
            std::string::npos);
  EXPECT_NE(error_of("sensor: [1, 2]\n").find("section 'sensor' must be a mapping"), std::string::npos);
  EXPECT_NE(error_of("sensor:\n  fps: [30]\n").find("sensor.fps"), std::string::npos);
  EXPECT_NE(error_of("{{{").find("not valid YAML"), std::string::npos);
  // Found by fuzz_config: a key that is itself a mapping.
  EXPECT_NE(error_of("dd:\n{}:\n.-: -\n").find("my.yaml"), std::string::npos);
  EXPECT_NE(error_of("sensor:\n  [1]: 2\n").find("unknown key 'sensor.(not a name)'"), std::string::npos);
}

TEST(Config, DuplicateKeysAndEmptyPathsAreNamed) {
  EXPECT_NE(error_of("guidance:\n  range_m: 1\n  range_m: 5\n").find("duplicate key 'guidance.range_m'"),
            std::string::npos);
  EXPECT_NE(error_of("sensor:\n  fps: 5\nsensor:\n  fps: 6\n").find("duplicate section 'sensor'"),
            std::string::npos);
  EXPECT_NE(error_of("daemon:\n  state_dir: \"\"\n").find("daemon.state_dir: expected a path"), std::string::npos);
  EXPECT_NE(error_of("daemon:\n  control_socket: \"\"\n").find("daemon.control_socket: expected a path"),
            std::string::npos);
  EXPECT_NE(error_of("perception:\n  threads: 100000\n").find("[0, 256]"), std::string::npos);
}

TEST(Config, MissingFileIsAClearError) {
  EXPECT_THROW(load_config("/nonexistent/hida.yaml"), Error);
}
