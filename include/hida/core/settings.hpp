// The vocabulary of settings: each module keeps its settings in a plain struct (the defaults are
// its member initialisers, the one source of them) and lists the keys of its section of
// config/hida.yaml beside it, as a Section of Keys that point into that struct. The config
// loader (hida/config/config.hpp) puts the sections together; parse_sections() here reads YAML
// into them. A Key can only be built from a field and a rule of matching type.
#pragma once

#include <string>
#include <variant>
#include <vector>

namespace hida {

// The most worker threads a setting (perception.threads) or a --threads option may ask for:
// more than any wearable has cores, few enough that creating them cannot exhaust the process.
constexpr int kMaxThreads = 256;

namespace settings {

struct IntRange {
  long long lo, hi;
};
struct RealRange {
  double lo, hi;
};
struct Choices {
  std::vector<std::string> values;
};                       // empty = any string
struct NonEmptyPath {};  // a path the daemon creates or binds: "" would be an unnamed error later
struct ClassScores {
  size_t count;
};  // [] or `count` scores in [0, 2] (above 1: never reached)

// The obstacle ranges the wearer may ask for, in the config (guidance.range_m) and by voice or
// hidactl ("set range 3"): one rule, because what is said must be what is applied.
inline constexpr RealRange kObstacleRangeM{0.3, 10.0};

class Key {
 public:
  Key(const char* name, int& field, IntRange rule) : name_(name), field_(&field), rule_(rule) {}
  Key(const char* name, double& field, RealRange rule) : name_(name), field_(&field), rule_(rule) {}
  Key(const char* name, bool& field) : name_(name), field_(&field), rule_(std::monostate{}) {}
  Key(const char* name, std::string& field, Choices rule)
      : name_(name), field_(&field), rule_(std::move(rule)) {}
  Key(const char* name, std::string& field, NonEmptyPath rule)
      : name_(name), field_(&field), rule_(rule) {}
  Key(const char* name, std::vector<double>& field, ClassScores rule)
      : name_(name), field_(&field), rule_(rule) {}

  const std::string& name() const { return name_; }
  // The current value as YAML text ("3", "0.5", "true", "okay hida", "[0.4, 0.5]").
  std::string value_text() const;
  // Sets the field from YAML text; "" on success, else why the text is not a valid value.
  std::string assign(const std::string& yaml_value);

 private:
  friend struct KeyAccess;
  std::string name_;
  std::variant<int*, double*, bool*, std::string*, std::vector<double>*> field_;
  std::variant<std::monostate, IntRange, RealRange, Choices, NonEmptyPath, ClassScores> rule_;
};

// One section of the file ("tracking:") and its keys, in the order the file documents them.
struct Section {
  std::string name;
  std::vector<Key> keys;
};

// Reads YAML text into the sections' fields; `origin` names the source in messages. Absent keys
// keep their values. Throws hida::Error naming every unknown section or key, duplicate and bad
// value ("tracking.pyramid_levels: expected an integer in [1, 6], got 'x'"), so that a typo
// never silently becomes a default; on error no field is changed.
void parse_sections(const std::string& yaml_text, const std::string& origin,
                    std::vector<Section>& sections);

}  // namespace settings
}  // namespace hida
