// What the wearer sets by voice or hidactl (obstacle range, verbosity, units, volume, speaking
// rate) outlives a restart and a reload: it is saved in <state_dir>/preferences.yaml after each change, in the config
// file's own format, and laid over the config at start and on every reload.
#pragma once

#include <string>

#include "hida/config/config.hpp"

namespace hida::daemon {

std::string preferences_path(const daemon::Settings& settings);
// Overlays the saved preferences on `config`. A missing file changes nothing; an unreadable or
// invalid one is logged and ignored (the config's own values stay), never fatal.
void apply_preferences(Config& config, const std::string& path);
// Writes the wearer's current range, verbosity, units, volume and rate atomically; a failure is logged.
void save_preferences(const Config& config, const std::string& path);

}  // namespace hida::daemon
