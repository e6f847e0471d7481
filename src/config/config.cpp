#include "hida/config/config.hpp"

#include "hida/core/files.hpp"

namespace hida {

std::vector<settings::Section> config_sections(Config& c) {
  return {sensor::settings_section(c.sensor),         tracking::settings_section(c.tracking),
          perception::settings_section(c.perception), guidance::settings_section(c.guidance),
          voice::settings_section(c.voice),           daemon::settings_section(c.daemon)};
}

Config parse_config(const std::string& text, const std::string& origin) {
  Config c;
  std::vector<settings::Section> sections = config_sections(c);
  settings::parse_sections(text, origin, sections);
  return c;
}

Config load_config(const std::string& path) { return parse_config(read_text_file(path), path); }

std::vector<std::string> config_keys() {
  Config c;
  std::vector<std::string> keys;
  for (const settings::Section& s : config_sections(c))
    for (const settings::Key& k : s.keys) keys.push_back(s.name + "." + k.name());
  return keys;
}

}  // namespace hida
