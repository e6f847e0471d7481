// The wearer's spoken settings (range, verbosity, volume) as hidad keeps them across restarts.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "daemon/preferences.hpp"

namespace fs = std::filesystem;
using namespace hida;

namespace {

std::string temp_path(const std::string& name) {
  const fs::path dir = fs::path(HIDA_TEST_TMP) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return (dir / "preferences.yaml").string();
}

}  // namespace

TEST(Preferences, WhatTheWearerSetComesBackAfterARestart) {
  const std::string path = temp_path("round-trip");
  Config set;
  set.guidance.range_m = 3.5;
  set.guidance.verbosity = "brief";
  set.guidance.units = "feet";
  set.voice.volume = 1.44;
  set.voice.speech_rate_wpm = 230;
  daemon::save_preferences(set, path);
  Config restarted;
  daemon::apply_preferences(restarted, path);
  EXPECT_DOUBLE_EQ(restarted.guidance.range_m, 3.5);
  EXPECT_EQ(restarted.guidance.verbosity, "brief");
  EXPECT_EQ(restarted.guidance.units, "feet");
  EXPECT_NEAR(restarted.voice.volume, 1.44, 1e-9);
  EXPECT_EQ(restarted.voice.speech_rate_wpm, 230);
  // Everything else is the config's.
  EXPECT_EQ(restarted.voice.wake_phrase, Config{}.voice.wake_phrase);
}

TEST(Preferences, AMissingOrDamagedFileLeavesTheConfigAsItIs) {
  Config c;
  c.guidance.range_m = 4;
  daemon::apply_preferences(c, temp_path("missing"));
  EXPECT_DOUBLE_EQ(c.guidance.range_m, 4);
  for (const char* text : {"guidance:\n  range_m: far\n", "{{{", "sensor:\n  fps: 5\n",
                           "guidance:\n  range_m: 50\n"}) {
    const std::string path = temp_path("damaged");
    std::ofstream(path) << text;
    Config d;
    d.guidance.range_m = 4;
    daemon::apply_preferences(d, path);
    EXPECT_DOUBLE_EQ(d.guidance.range_m, 4) << text;
    EXPECT_EQ(d.sensor.camera.fps, Config{}.sensor.camera.fps) << text;
  }
}

TEST(Preferences, AVolumeAboveTheConfigsLimitIsSavedAtTheLimit) {
  const std::string path = temp_path("loud");
  Config loud;
  loud.voice.volume = 3.1;  // "louder" several times over
  daemon::save_preferences(loud, path);
  Config restarted;
  daemon::apply_preferences(restarted, path);
  EXPECT_DOUBLE_EQ(restarted.voice.volume, 2.0);
}
