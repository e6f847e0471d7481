#include "hida/core/settings.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <yaml-cpp/yaml.h>

#include "hida/core/error.hpp"

namespace hida::settings {

namespace {

std::string scalar_text(const YAML::Node& n) {
  return n.IsScalar() ? n.Scalar() : "(not a scalar)";
}

// Each pair of field and rule a Key can be built from: the value in `n`, or why it is invalid.
std::string assign(int* out, const YAML::Node& n, IntRange r) {
  long long v;
  if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v) || v < r.lo || v > r.hi)
    return strprintf("expected an integer in [%lld, %lld], got '%s'", r.lo, r.hi,
                     scalar_text(n).c_str());
  *out = int(v);
  return {};
}
std::string assign(double* out, const YAML::Node& n, RealRange r) {
  double v;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v) || v < r.lo ||
      v > r.hi)
    return strprintf("expected a number in [%g, %g], got '%s'", r.lo, r.hi, scalar_text(n).c_str());
  *out = v;
  return {};
}
std::string assign(bool* out, const YAML::Node& n, std::monostate) {
  bool v;
  if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v))
    return strprintf("expected true or false, got '%s'", scalar_text(n).c_str());
  *out = v;
  return {};
}
std::string assign(std::vector<double>* out, const YAML::Node& n, ClassScores r) {
  if (!n.IsSequence() || (n.size() != 0 && n.size() != r.count))
    return strprintf("expected [] or a list of %zu scores (one per class), got %s", r.count,
                     n.IsSequence() ? strprintf("%zu values", n.size()).c_str()
                                    : ("'" + scalar_text(n) + "'").c_str());
  std::vector<double> v;
  for (const YAML::Node& e : n) {
    double x;
    if (!e.IsScalar() || !YAML::convert<double>::decode(e, x) || !std::isfinite(x) || x < 0 ||
        x > 2)
      return strprintf("expected scores in [0, 2], got '%s'", scalar_text(e).c_str());
    v.push_back(x);
  }
  *out = std::move(v);
  return {};
}
std::string assign(std::string* out, const YAML::Node& n, NonEmptyPath) {
  if (!n.IsScalar() || n.Scalar().empty()) return "expected a path, got an empty value";
  *out = n.Scalar();
  return {};
}
std::string assign(std::string* out, const YAML::Node& n, const Choices& choices) {
  if (!n.IsScalar()) return "expected a string";
  const auto& c = choices.values;
  if (!c.empty() && std::find(c.begin(), c.end(), n.Scalar()) == c.end()) {
    std::string list;
    for (const auto& s : c) list += (list.empty() ? "" : ", ") + s;
    return strprintf("expected one of %s, got '%s'", list.c_str(), n.Scalar().c_str());
  }
  *out = n.Scalar();
  return {};
}
// The constructors of Key admit no other pairs.
template <typename Field, typename Rule>
std::string assign(Field*, const YAML::Node&, const Rule&) {
  return "internal: a key whose field and rule do not match";
}

// A mapping key as text; YAML allows keys that are mappings or sequences, which no HIDA key is.
std::string key_text(const YAML::Node& key) {
  return key.IsScalar() ? key.Scalar() : "(not a name)";
}

}  // namespace

struct KeyAccess {
  static std::string assign(Key& k, const YAML::Node& n) {
    return std::visit(
        [&](auto* field, const auto& rule) { return settings::assign(field, n, rule); }, k.field_,
        k.rule_);
  }
};

std::string Key::value_text() const {
  YAML::Emitter out;
  out << YAML::Flow;
  std::visit([&](const auto* field) { out << *field; }, field_);
  return out.c_str();
}

std::string Key::assign(const std::string& yaml_value) {
  try {
    return KeyAccess::assign(*this, YAML::Load(yaml_value));
  } catch (const YAML::Exception& e) { return std::string("not valid YAML: ") + e.what(); }
}

static void parse_checked(const std::string& text, const std::string& origin,
                          std::vector<Section>& sections) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) { fail("%s: not valid YAML: %s", origin.c_str(), e.what()); }
  if (root.IsNull()) return;
  if (!root.IsMap())
    fail("%s: expected a mapping of sections (sensor:, tracking:, ...)", origin.c_str());

  std::vector<std::string> problems;
  std::set<std::string> seen_sections;
  std::vector<std::pair<Key*, std::string>> before;  // every key's value, restored on error
  for (const auto& entry : root) {
    const std::string name = key_text(entry.first);
    const auto section = std::find_if(sections.begin(), sections.end(),
                                      [&](const Section& s) { return s.name == name; });
    if (section == sections.end()) {
      problems.push_back(strprintf("unknown section '%s'", name.c_str()));
      continue;
    }
    if (!seen_sections.insert(name).second) {
      problems.push_back(strprintf("duplicate section '%s'", name.c_str()));
      continue;
    }
    if (entry.second.IsNull()) continue;
    if (!entry.second.IsMap()) {
      problems.push_back(strprintf("section '%s' must be a mapping", name.c_str()));
      continue;
    }
    std::set<std::string> seen;
    for (const auto& kv : entry.second) {
      const std::string key = key_text(kv.first);
      const std::string full = name + "." + key;
      auto k = std::find_if(section->keys.begin(), section->keys.end(),
                            [&](const Key& x) { return x.name() == key; });
      if (k == section->keys.end()) {
        problems.push_back(strprintf("unknown key '%s'", full.c_str()));
      } else if (!seen.insert(key).second) {
        // yaml-cpp keeps the first of two equal keys: which one the writer meant is unknowable.
        problems.push_back(strprintf("duplicate key '%s'", full.c_str()));
      } else {
        before.emplace_back(&*k, k->value_text());
        const std::string why = KeyAccess::assign(*k, kv.second);
        if (!why.empty()) problems.push_back(full + ": " + why);
      }
    }
  }
  if (!problems.empty()) {
    for (auto& [key, text] : before) key->assign(text);
    std::string msg = origin + ":";
    for (const auto& p : problems) msg += "\n  " + p;
    throw Error(msg);
  }
}

void parse_sections(const std::string& text, const std::string& origin,
                    std::vector<Section>& sections) {
  try {
    parse_checked(text, origin, sections);
  } catch (const YAML::Exception& e) {
    // Whatever yaml-cpp still objects to reaches the user as a config error, not a crash.
    fail("%s: %s", origin.c_str(), e.what());
  }
}

}  // namespace hida::settings
