#include "hida/core/config.hpp"

#include <cmath>
#include <filesystem>
#include <set>
#include <yaml-cpp/yaml.h>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"

namespace hida {

namespace {

// One description per key: where it lives in Config and which values are valid. `visit_fields`
// is the single list of keys; parsing and config_keys() both walk it.
struct IntRange { long long lo, hi; };
struct RealRange { double lo, hi; };
using Choices = std::vector<std::string>;  // empty = any string
struct NonEmptyPath {};  // a path the daemon creates or binds: "" would be an unnamed error later
struct ClassScores {};   // [] or one score in [0, 2] per benchmark class (above 1: never reached)

template <typename F>
void visit_fields(Config& c, F&& f) {
  auto& s = c.sensor;
  f("sensor.source", s.source, Choices{});
  f("sensor.width", s.width, IntRange{16, 4096});
  f("sensor.height", s.height, IntRange{16, 4096});
  f("sensor.fps", s.fps, IntRange{1, 120});
  f("sensor.ring_capacity", s.ring_capacity, IntRange{2, 256});
  f("sensor.stall_timeout_s", s.stall_timeout_s, RealRange{0.05, 60});
  f("sensor.reconnect_max_s", s.reconnect_max_s, RealRange{0.1, 600});
  f("sensor.disable_free_fall_detection", s.disable_free_fall_detection, true);

  auto& t = c.tracking;
  f("tracking.pyramid_levels", t.pyramid_levels, IntRange{1, 6});
  f("tracking.icp_iterations", t.icp_iterations, IntRange{1, 100});
  f("tracking.max_depth_m", t.max_depth_m, RealRange{0.5, 20});
  f("tracking.keyframe_translation_m", t.keyframe_translation_m, RealRange{0.001, 10});
  f("tracking.keyframe_rotation_deg", t.keyframe_rotation_deg, RealRange{0.1, 180});
  f("tracking.map_voxel_m", t.map_voxel_m, RealRange{0.005, 0.5});
  f("tracking.loss_timeout_s", t.loss_timeout_s, RealRange{0.05, 10});

  auto& p = c.perception;
  f("perception.model", p.model, Choices{});
  f("perception.max_points", p.max_points, IntRange{1000, 5000000});
  f("perception.voxel_m", p.voxel_m, RealRange{0.005, 0.2});
  f("perception.threads", p.threads, IntRange{0, kMaxThreads});

  auto& g = c.guidance;
  f("guidance.range_m", g.range_m, RealRange{Config::Guidance::kMinRangeM, Config::Guidance::kMaxRangeM});
  f("guidance.body_width_m", g.body_width_m, RealRange{0.2, 2});
  f("guidance.ankle_height_m", g.ankle_height_m, RealRange{0, 1});
  f("guidance.head_height_m", g.head_height_m, RealRange{0.5, 3});
  f("guidance.wording", g.wording, Choices{"clock", "relative"});
  f("guidance.verbosity", g.verbosity, Choices{"brief", "normal", "detailed"});
  f("guidance.certain_thresholds", g.certain_thresholds, ClassScores{});
  f("guidance.maybe_thresholds", g.maybe_thresholds, ClassScores{});

  auto& v = c.voice;
  f("voice.wake_phrase", v.wake_phrase, Choices{});
  f("voice.wake_threshold", v.wake_threshold, RealRange{1e-60, 1});
  f("voice.wake_check", v.wake_check, RealRange{-100, 0});
  f("voice.capture_device", v.capture_device, Choices{});
  f("voice.playback_device", v.playback_device, Choices{});
  f("voice.button_device", v.button_device, Choices{});
  f("voice.volume", v.volume, RealRange{0, 2});
  f("voice.speech_rate_wpm", v.speech_rate_wpm, IntRange{80, 450});
  f("voice.listen_timeout_s", v.listen_timeout_s, RealRange{0.5, 60});

  auto& d = c.daemon;
  f("daemon.state_dir", d.state_dir, NonEmptyPath{});
  f("daemon.control_socket", d.control_socket, NonEmptyPath{});
  f("daemon.scan_duration_s", d.scan_duration_s, RealRange{2, 120});
  f("daemon.max_saved_scans", d.max_saved_scans, IntRange{0, 10000});
  f("daemon.max_saved_scans_mb", d.max_saved_scans_mb, IntRange{1, 1000000});
  f("daemon.log_level", d.log_level, Choices{"error", "warning", "notice", "info", "debug"});
}

std::string scalar_text(const YAML::Node& n) { return n.IsScalar() ? n.Scalar() : "(not a scalar)"; }

// Assigns a YAML scalar to a field, or returns the reason it cannot.
std::string assign(int& out, const YAML::Node& n, IntRange r) {
  long long v;
  if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v) || v < r.lo || v > r.hi)
    return strprintf("expected an integer in [%lld, %lld], got '%s'", r.lo, r.hi, scalar_text(n).c_str());
  out = int(v);
  return {};
}
std::string assign(double& out, const YAML::Node& n, RealRange r) {
  double v;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v) || v < r.lo || v > r.hi)
    return strprintf("expected a number in [%g, %g], got '%s'", r.lo, r.hi, scalar_text(n).c_str());
  out = v;
  return {};
}
std::string assign(bool& out, const YAML::Node& n, bool) {
  bool v;
  if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v))
    return strprintf("expected true or false, got '%s'", scalar_text(n).c_str());
  out = v;
  return {};
}
std::string assign(std::vector<double>& out, const YAML::Node& n, ClassScores) {
  constexpr size_t kClassCount = 20;  // labels.hpp's kNumClasses (core's config has no labels)
  if (!n.IsSequence() || (n.size() != 0 && n.size() != kClassCount))
    return strprintf("expected [] or a list of %zu scores (one per class), got %s", kClassCount,
                     n.IsSequence() ? strprintf("%zu values", n.size()).c_str() : ("'" + scalar_text(n) + "'").c_str());
  std::vector<double> v;
  for (const YAML::Node& e : n) {
    double x;
    if (!e.IsScalar() || !YAML::convert<double>::decode(e, x) || !std::isfinite(x) || x < 0 || x > 2)
      return strprintf("expected scores in [0, 2], got '%s'", scalar_text(e).c_str());
    v.push_back(x);
  }
  out = std::move(v);
  return {};
}
std::string assign(std::string& out, const YAML::Node& n, NonEmptyPath) {
  if (!n.IsScalar() || n.Scalar().empty()) return "expected a path, got an empty value";
  out = n.Scalar();
  return {};
}
std::string assign(std::string& out, const YAML::Node& n, const Choices& choices) {
  if (!n.IsScalar()) return "expected a string";
  if (!choices.empty() && std::find(choices.begin(), choices.end(), n.Scalar()) == choices.end()) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
    return strprintf("expected one of %s, got '%s'", list.c_str(), n.Scalar().c_str());
  }
  out = n.Scalar();
  return {};
}

}  // namespace

// A mapping key as text; YAML allows keys that are mappings or sequences, which no HIDA key is.
static std::string key_text(const YAML::Node& key) { return key.IsScalar() ? key.Scalar() : "(not a name)"; }

static Config parse_config_checked(const std::string& text, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    fail("%s: not valid YAML: %s", origin.c_str(), e.what());
  }
  Config c;
  if (root.IsNull()) return c;
  if (!root.IsMap()) fail("%s: expected a mapping of sections (sensor:, tracking:, ...)", origin.c_str());

  std::vector<std::string> problems;
  std::set<std::string> known_sections, known_keys, seen_sections;
  visit_fields(c, [&](const std::string& key, auto&, const auto&) {
    known_keys.insert(key);
    known_sections.insert(key.substr(0, key.find('.')));
  });
  for (const auto& section : root) {
    const std::string name = key_text(section.first);
    if (!known_sections.count(name)) {
      problems.push_back(strprintf("unknown section '%s'", name.c_str()));
      continue;
    }
    if (!seen_sections.insert(name).second) {
      problems.push_back(strprintf("duplicate section '%s'", name.c_str()));
      continue;
    }
    if (section.second.IsNull()) continue;
    if (!section.second.IsMap()) {
      problems.push_back(strprintf("section '%s' must be a mapping", name.c_str()));
      continue;
    }
    std::set<std::string> seen;
    for (const auto& kv : section.second) {
      const std::string key = name + "." + key_text(kv.first);
      if (!known_keys.count(key)) problems.push_back(strprintf("unknown key '%s'", key.c_str()));
      // yaml-cpp keeps the first of two equal keys: which one the writer meant is unknowable.
      else if (!seen.insert(key).second) problems.push_back(strprintf("duplicate key '%s'", key.c_str()));
    }
  }
  visit_fields(c, [&](const std::string& key, auto& field, const auto& valid) {
    const auto dot = key.find('.');
    const YAML::Node section = root[key.substr(0, dot)];
    if (!section || !section.IsMap()) return;
    const YAML::Node value = section[key.substr(dot + 1)];
    if (!value) return;
    const std::string why = assign(field, value, valid);
    if (!why.empty()) problems.push_back(key + ": " + why);
  });
  if (!problems.empty()) {
    std::string msg = origin + ":";
    for (const auto& p : problems) msg += "\n  " + p;
    throw Error(msg);
  }
  return c;
}

Config parse_config(const std::string& text, const std::string& origin) {
  try {
    return parse_config_checked(text, origin);
  } catch (const YAML::Exception& e) {
    // Whatever yaml-cpp still objects to reaches the user as a config error, not a crash.
    fail("%s: %s", origin.c_str(), e.what());
  }
}

Config load_config(const std::string& path) { return parse_config(read_text_file(path), path); }

std::string resolve_data_path(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty() || fs::path(path).is_absolute() || fs::exists(path)) return path;
  const fs::path installed = fs::path(HIDA_DATA_DIR) / path;
  return fs::exists(installed) ? installed.string() : path;
}

std::vector<std::string> config_keys() {
  Config c;
  std::vector<std::string> keys;
  visit_fields(c, [&](const std::string& key, auto&, const auto&) { keys.push_back(key); });
  return keys;
}

}  // namespace hida
