// What the wearer hears: names for classes and directions, the sentences of an answer (most
// urgent first, a short and a long form each), and handing them out within a word budget.
// The users of the original system found its speech too long: brief and normal answers use
// the short forms only.
#include <numbers>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>

#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "hida/wording/wording.hpp"
#include "wording/words.hpp"

namespace hida::wording {

using namespace guidance;  // the scene and reports it words

namespace {

constexpr std::string_view kHours[] = {"twelve", "one",   "two",   "three", "four", "five",
                                       "six",    "seven", "eight", "nine",  "ten",  "eleven"};
constexpr std::string_view kRelative[] = {
    "ahead",  "slightly right", "half right", "right", "sharp right", "behind right",
    "behind", "behind left",    "sharp left", "left",  "half left",   "slightly left"};

std::string class_words(int class_index) {
  if (class_index < 0 || class_index >= kNumClasses) return "obstacle";
  return spoken_class(kClasses[class_index].name);
}

// "desk", "desk and cabinet", "maybe a desk", "obstacle": the obstacle's name, then the other
// names of the objects merged into it (certain ones, and in the long form the maybes too), at
// most `most` names in the short form.
std::string obstacle_name(const SceneModel& scene, const Obstacle& o, bool full, size_t most = 2) {
  if (o.certainty == Certainty::maybe) return "maybe a " + class_words(o.class_index);
  std::vector<std::string> names{class_words(o.class_index)};
  for (Certainty level : {Certainty::certain, Certainty::maybe}) {
    if (level == Certainty::maybe && !full) break;
    for (int k : o.objects) {
      const SceneObject& m = scene.objects[k];
      const std::string n =
          (level == Certainty::maybe ? "maybe a " : "") + class_words(m.class_index);
      if (m.certainty == level && std::find(names.begin(), names.end(), n) == names.end() &&
          std::find(names.begin(), names.end(), class_words(m.class_index)) == names.end())
        names.push_back(n);
    }
  }
  if (!full && names.size() > most) names.resize(most);
  std::string out;
  for (size_t i = 0; i < names.size(); ++i)
    out += (i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + names[i];
  return out;
}

// "between ten and two o'clock" / "from slightly left to half right"; empty for one sector.
std::string span_words(int first, int last, Directions wording) {
  if (first == last) return "";
  if (wording == Directions::clock)
    return "between " + std::string(kHours[first]) + " and " + std::string(kHours[last]) +
           " o'clock";
  return "from " + std::string(kRelative[first]) + " to " + std::string(kRelative[last]);
}

// Several sectors in one phrase: "five, seven o'clock" / "behind right, behind left".
std::string sectors_words(const std::vector<int>& sectors, Directions wording) {
  std::string out;
  for (size_t i = 0; i < sectors.size(); ++i) {
    if (i) out += ", ";
    out += wording == Directions::clock ? std::string(kHours[sectors[i]])
                                        : std::string(kRelative[sectors[i]]);
  }
  return wording == Directions::clock ? out + " o'clock" : out;
}

// Keeps as many leading sectors as fit a brief sentence built by `make`.
std::string fit_brief(std::vector<int> sectors, Directions wording,
                      const std::function<std::string(const std::string&)>& make) {
  while (sectors.size() > 1 &&
         count_words(make(sectors_words(sectors, wording))) > word_budget(Verbosity::brief))
    sectors.pop_back();
  return make(sectors_words(sectors, wording));
}

// Unscanned sectors as parts of the body: "behind you", "to your left and behind you".
std::string unscanned_region_words(const std::array<bool, kSectors>& unscanned) {
  struct Region {
    std::string_view words;
    std::array<int, 3> sectors;
  };
  constexpr Region kRegions[] = {{"ahead", {11, 0, 1}},
                                 {"to your right", {2, 3, 4}},
                                 {"behind you", {5, 6, 7}},
                                 {"to your left", {8, 9, 10}}};
  std::vector<std::string_view> parts;
  for (const Region& r : kRegions)
    if (std::any_of(r.sectors.begin(), r.sectors.end(), [&](int s) { return unscanned[s]; }))
      parts.push_back(r.words);
  std::string out;
  for (size_t i = 0; i < parts.size(); ++i)
    out += (i == 0 ? "" : i + 1 == parts.size() ? " and " : ", ") + std::string(parts[i]);
  return out;
}

bool in_front(int sector) { return sector <= 2 || sector >= 10; }

// The short form of a sentence about an obstacle, with as many of its names as fit the brief
// budget (its own name at least).
template <typename Make>
std::string brief_naming(const SceneModel& scene, const Obstacle& o, Make make) {
  std::string s = make(obstacle_name(scene, o, false));
  if (count_words(s) > word_budget(Verbosity::brief)) s = make(obstacle_name(scene, o, false, 1));
  return s;
}

Sentence obstacle_sentence(const SceneModel& scene, const Obstacle& o, const Phrasing& phrasing,
                           const std::string& lead) {
  const Directions wording = phrasing.directions;
  const std::string full_name = obstacle_name(scene, o, true);
  const std::string dir = direction_words(o.sector, wording);
  const std::string span = span_words(o.span_first, o.span_last, wording);
  Sentence s;
  s.brief = brief_naming(scene, o, [&](const std::string& name) {
    return lead + (lead.empty() ? capitalised(name) : name) + ", " +
           distance_words(o.distance_m, phrasing) + ", " + dir + ".";
  });
  s.full = lead + (lead.empty() ? capitalised(full_name) : full_name) + " at " + dir + ", " +
           distance_words(o.distance_m, phrasing) + (span.empty() ? "" : ", " + span) + ".";
  return s;
}

}  // namespace

Verbosity parse_verbosity(std::string_view v) {
  if (v == "brief") return Verbosity::brief;
  if (v == "normal") return Verbosity::normal;
  if (v == "detailed") return Verbosity::detailed;
  fail("guidance.verbosity: expected brief, normal or detailed, got '%.*s'",
       static_cast<int>(v.size()), v.data());
}

Directions parse_directions(std::string_view v) {
  if (v == "clock") return Directions::clock;
  if (v == "relative") return Directions::relative;
  fail("guidance.wording: expected clock or relative, got '%.*s'", static_cast<int>(v.size()),
       v.data());
}

int word_budget(Verbosity v) {
  switch (v) {
    case Verbosity::brief: return 8;
    case Verbosity::normal: return 20;
    case Verbosity::detailed: return 40;
  }
  return 20;
}

int count_words(std::string_view text) {
  int n = 0;
  bool in_word = false;
  for (char c : text) {
    const bool space = std::isspace(static_cast<unsigned char>(c)) != 0;
    if (!space && !in_word) ++n;
    in_word = !space;
  }
  return n;
}

std::string direction_words(int sector, Directions wording) {
  sector = ((sector % kSectors) + kSectors) % kSectors;
  return wording == Directions::clock ? std::string(kHours[sector]) + " o'clock"
                                      : std::string(kRelative[sector]);
}

Units parse_units(std::string_view v) {
  if (v == "metres") return Units::metres;
  if (v == "feet") return Units::feet;
  if (v == "steps") return Units::steps;
  fail("guidance.units: expected metres, feet or steps, got '%.*s'", static_cast<int>(v.size()),
       v.data());
}

const char* to_string(Units units) {
  switch (units) {
    case Units::metres: return "metres";
    case Units::feet: return "feet";
    case Units::steps: return "steps";
  }
  return "metres";
}

Phrasing phrasing_of(const Settings& settings) {
  return {parse_directions(settings.wording), parse_units(settings.units), settings.step_length_m};
}

std::string distance_words(double metres, const Phrasing& phrasing) {
  switch (phrasing.units) {
    case Units::metres:
      // Under a metre a tenth of a metre is easier heard as centimetres; 0.95 m is a metre.
      if (metres < 0.95)
        return strprintf("%d centimetres",
                         std::max(10, static_cast<int>(std::lround(metres * 10)) * 10));
      return tenths(metres) + (tenths(metres) == "1" ? " metre" : " metres");
    case Units::feet: {
      // Whole feet: a tenth of a foot is 3 cm, finer than the map. Never "0 feet".
      const long feet = std::max(1L, std::lround(metres / 0.3048));
      return std::to_string(feet) + (feet == 1 ? " foot" : " feet");
    }
    case Units::steps: {
      // Half steps up to three steps, where half a step decides whether the wearer stops short;
      // whole steps beyond. Under half a step it is within reach.
      const double steps = metres / phrasing.step_m;
      if (steps < 0.5) return "within a step";
      if (steps < 3) {
        const double halves = std::round(steps * 2) / 2;
        if (halves == 0.5) return "half a step";
        return tenths(halves) + (halves == 1 ? " step" : " steps");
      }
      const long whole = std::lround(steps);
      return std::to_string(whole) + " steps";
    }
  }
  return "";
}

std::vector<Sentence> describe(const SceneModel& scene, const ObstacleReport& rep,
                               const Phrasing& phrasing) {
  const Directions wording = phrasing.directions;
  std::vector<Sentence> out;
  // Walls are everywhere in a room: name them only when they are what is ahead.
  std::vector<const Obstacle*> named;
  for (const Obstacle& o : rep.obstacles)
    if (o.class_index != 0 || in_front(o.sector)) named.push_back(&o);
  // Something within arm's reach in front comes before everything else.
  size_t first_other = 0;
  if (!named.empty() && named.front()->distance_m < 0.7 && in_front(named.front()->sector)) {
    out.push_back(obstacle_sentence(scene, *named.front(), phrasing, "Stop, "));
    first_other = 1;
  }
  const std::string range = distance_words(rep.range_m, phrasing);
  if (!rep.free.empty()) {
    for (size_t i = 0; i < rep.free.size() && i < 3; ++i) {
      const std::string dir = direction_words(rep.free[i].sector, wording);
      const bool everywhere = rep.free[i].width_rad >= 2 * std::numbers::pi - 1e-9;
      if (everywhere) {
        out.push_back(
            {"All clear within " + range + ".", "Nothing in the way within " + range + "."});
      } else if (i == 0) {
        out.push_back(
            {"Free at " + dir + ".", "The way is free at " + dir + ", clear for " + range + "."});
      } else {
        out.push_back({"Also free at " + dir + ".", "Also free at " + dir + "."});
      }
    }
  } else if (!rep.unscanned_fallback.empty()) {
    out.push_back(
        {fit_brief(rep.unscanned_fallback, wording,
                   [](const std::string& d) { return "No free way; unscanned at " + d + "."; }),
         "No free way within " + range + "; not scanned, maybe passable: " +
             sectors_words(rep.unscanned_fallback, wording) + "."});
  } else {
    out.push_back(
        {"No free way within " + range + ".", "Blocked all around within " + range + "."});
  }
  for (size_t i = first_other; i < named.size(); ++i)
    out.push_back(obstacle_sentence(scene, *named[i], phrasing, ""));
  if (!rep.free.empty()) {
    std::vector<int> unscanned;
    for (int s = 0; s < kSectors; ++s)
      if (rep.unscanned[s]) unscanned.push_back(s);
    if (!unscanned.empty())
      out.push_back({fit_brief(unscanned, wording,
                               [](const std::string& d) { return "Unscanned: " + d + "."; }),
                     "Not scanned: " + sectors_words(unscanned, wording) + "."});
  }
  return out;
}

namespace {

// "No chair in the scanned area", and which part of the room was not scanned.
std::vector<Sentence> not_found_sentences(const FindReport& rep, const std::string& wanted) {
  std::vector<Sentence> out{
      {"No " + wanted + " in the scanned area.", "No " + wanted + " in the scanned area."}};
  const std::string region = unscanned_region_words(rep.unscanned);
  if (!region.empty()) {
    out.back().full.pop_back();
    out.back().full += "; the part " + region + " is unscanned.";
    std::string brief = "The part " + region + " is unscanned.";
    if (count_words(brief) > word_budget(Verbosity::brief)) brief = "Unscanned: " + region + ".";
    if (count_words(brief) > word_budget(Verbosity::brief))
      brief = "Most of the room is unscanned.";
    out.push_back({brief, ""});  // the long form said it already
  }
  return out;
}

// One warning per physical obstacle in the corridor to the target; two doors at the same
// distance are one warning in the short form, the long form names each one's direction.
void add_warnings(const SceneModel& scene, const FindReport& rep, const Phrasing& phrasing,
                  std::vector<Sentence>& out) {
  const Directions wording = phrasing.directions;
  for (const Obstacle& o : rep.on_the_way) {
    Sentence warning{
        brief_naming(scene, o,
                     [&](const std::string& name) {
                       return "Attention, " + name + " on the way, " +
                              distance_words(o.distance_m, phrasing) + ".";
                     }),
        "Attention, " + std::string(o.certainty == Certainty::maybe ? "" : "a ") +
            obstacle_name(scene, o, true) + " in this direction, " +
            distance_words(o.distance_m, phrasing) +
            (o.sector != rep.view.sector ? ", at " + direction_words(o.sector, wording) : "") +
            "."};
    auto said = [&](auto field) {
      return std::any_of(out.begin(), out.end(),
                         [&](const Sentence& s) { return s.*field == warning.*field; });
    };
    if (said(&Sentence::brief)) warning.brief.clear();
    if (said(&Sentence::full)) warning.full.clear();
    if (!warning.brief.empty() || !warning.full.empty()) out.push_back(std::move(warning));
  }
}

}  // namespace

// In the wearer's order: the target, the first leg when it is a detour (never cut by the
// budget), one warning per obstacle on the way, then how far it is to walk.
std::vector<Sentence> describe(const SceneModel& scene, const FindReport& rep,
                               const Phrasing& phrasing) {
  const Directions wording = phrasing.directions;
  std::vector<Sentence> out;
  std::vector<std::string> asked_words = request_words(rep.asked);
  if (asked_words.size() > 3) asked_words.erase(asked_words.begin(), asked_words.end() - 3);
  std::string asked;
  for (const std::string& w : asked_words) asked += (asked.empty() ? "" : " ") + w;
  if (rep.asked_class < 0) {
    out.push_back({"I don't know " + (asked.empty() ? std::string("that") : "a " + asked) + ".",
                   "I don't know " + (asked.empty() ? std::string("that") : "a " + asked) +
                       "; try chair, table, sofa, bed or door."});
    return out;
  }
  const std::string wanted = class_words(rep.asked_class);
  if (rep.object < 0) return not_found_sentences(rep, wanted);
  const std::string found = class_words(rep.found_class);
  const bool maybe = rep.certainty == Certainty::maybe;
  if (maybe)
    out.push_back({"No certain " + wanted + ".", "I found no " + wanted + " I am sure of."});
  else if (rep.found_class != rep.asked_class)
    out.push_back(
        {"No " + wanted + ", but a " + found + ".", "No " + wanted + ", but a " + found + "."});
  const std::string dir = direction_words(rep.view.sector, wording);
  const std::string dist = distance_words(rep.view.distance_m, phrasing);
  if (maybe)
    out.push_back({"Maybe a " + found + ", " + dist + ", " + dir + ".",
                   "Maybe a " + found + ", " + dist + ", at " + dir + "."});
  else
    out.push_back({capitalised(found) + ", " + dist + ", " + dir + ".",
                   "Found a " + found + ", " + dist + ", at " + dir + "."});
  if (!rep.straight && rep.first_leg_sector != rep.view.sector) {  // a detour worth naming
    const std::string leg = direction_words(rep.first_leg_sector, wording);
    out.push_back({"Go " + leg + " first, " + distance_words(rep.first_leg_m, phrasing) + ".",
                   "Go around: head " + leg + " first for " +
                       distance_words(rep.first_leg_m, phrasing) + ", then ask again.",
                   true});
  }
  add_warnings(scene, rep, phrasing, out);
  if (rep.walking_m > 0 && rep.walking_m > rep.view.distance_m + 0.5)
    out.push_back({distance_words(rep.walking_m, phrasing) + " to walk.",
                   "About " + distance_words(rep.walking_m, phrasing) + " to walk."});
  return out;
}

std::string Speech::say(std::vector<Sentence> sentences) {
  sentences_ = std::move(sentences);
  next_ = 0;
  last_ = next_chunk();
  return last_;
}

std::string Speech::more() {
  last_ = has_more() ? next_chunk() : "Nothing more.";
  return last_;
}

std::string Speech::next_chunk() {
  const int budget = word_budget(verbosity_);
  std::string chunk;
  int words = 0;
  while (next_ < sentences_.size()) {
    const std::string& s =
        verbosity_ == Verbosity::detailed ? sentences_[next_].full : sentences_[next_].brief;
    const int n = count_words(s);
    if (n == 0) {  // said within another sentence's long form
      ++next_;
      continue;
    }
    // The way to go is said with the sentence before it (the target) whatever the budget.
    const bool must = sentences_[next_].essential;
    if (!chunk.empty() && words + n > budget && !must) break;
    chunk += (chunk.empty() ? "" : " ") + s;
    words += n;
    ++next_;
  }
  return chunk;
}

}  // namespace hida::wording