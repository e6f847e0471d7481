// HIDA's configuration, config/hida.yaml: the settings of every module, each section owned by
// its module (its Settings struct holds the defaults, its settings_section() the keys and their
// valid values). Loading rejects unknown keys and bad values by name ("tracking.pyramid_levels:
// expected an integer in [1, 6], got 'x'"), so a typo never silently becomes a default.
#pragma once

#include <string>
#include <vector>

#include "hida/daemon/daemon.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/perception/perception.hpp"
#include "hida/sensor/sensor.hpp"
#include "hida/tracking/tracking.hpp"
#include "hida/voice/voice.hpp"

namespace hida {

struct Config {
  sensor::Settings sensor;
  tracking::Settings tracking;
  perception::Settings perception;
  guidance::Settings guidance;
  voice::Settings voice;
  daemon::Settings daemon;
};

// Every section's keys, pointing into `config`, in file order.
std::vector<settings::Section> config_sections(Config& config);
// Parses YAML text; `origin` names the source in error messages. Keys that are absent keep
// their defaults. Throws hida::Error naming every unknown key or bad value.
Config parse_config(const std::string& yaml_text, const std::string& origin);
Config load_config(const std::string& path);
// Every key as "section.key", in file order (what config/hida.yaml must document).
std::vector<std::string> config_keys();

}  // namespace hida
