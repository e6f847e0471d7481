#include "preferences.hpp"

#include <algorithm>
#include <filesystem>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/log.hpp"

namespace hida::daemon {

std::string preferences_path(const daemon::Settings& settings) {
  return settings.state_dir + "/preferences.yaml";
}

void apply_preferences(Config& config, const std::string& path) {
  if (!std::filesystem::exists(path)) return;
  try {
    // Only these two sections: a preferences file that sets anything else is not one of ours.
    Config merged = config;
    std::vector<settings::Section> sections{guidance::settings_section(merged.guidance),
                                            voice::settings_section(merged.voice)};
    settings::parse_sections(read_text_file(path), path, sections);
    config = merged;
    log::notice("preferences: %s (range %.1f m, verbosity %s, units %s, volume %.2f, rate %d wpm)",
                path.c_str(), config.guidance.range_m, config.guidance.verbosity.c_str(),
                config.guidance.units.c_str(), config.voice.volume, config.voice.speech_rate_wpm);
  } catch (const std::exception& e) {
    log::error("preferences: ignored, the config's values stay: %s", e.what());
  }
}

void save_preferences(const Config& config, const std::string& path) {
  try {
    write_text_file_atomically(
        path, strprintf("# What the wearer set by voice or hidactl; hidad rewrites this file.\n"
                        "guidance:\n  range_m: %.2f\n  verbosity: %s\n  units: %s\n"
                        "voice:\n  volume: %.3f\n  speech_rate_wpm: %d\n",
                        config.guidance.range_m, config.guidance.verbosity.c_str(),
                        config.guidance.units.c_str(), std::clamp(config.voice.volume, 0.0, 2.0),
                        config.voice.speech_rate_wpm));
  } catch (const std::exception& e) { log::error("preferences: not saved: %s", e.what()); }
}

}  // namespace hida::daemon
