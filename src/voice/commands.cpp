// The command vocabulary: the tables below generate both the JSGF grammar (what the recogniser
// can hear) and the text parser (what hidactl can type), so the two can never disagree.
#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <span>
#include <string>
#include <vector>

#include "hida/core/labels.hpp"
#include "hida/voice/voice.hpp"

namespace hida::voice {
namespace {

struct Phrase {
  std::string_view words;
  CommandKind kind;
};

// Every fixed phrase. Words must be in the CMU dictionary (the recogniser rejects others).
constexpr std::array kPhrases{
    Phrase{"scan", CommandKind::start_scan},
    Phrase{"start", CommandKind::start_scan},
    Phrase{"start scan", CommandKind::start_scan},
    Phrase{"scan the room", CommandKind::start_scan},
    Phrase{"stop", CommandKind::stop},
    Phrase{"cancel", CommandKind::stop},
    Phrase{"obstacles", CommandKind::obstacles},
    Phrase{"what is around", CommandKind::obstacles},
    Phrase{"where can i go", CommandKind::obstacles},
    Phrase{"repeat", CommandKind::repeat},
    Phrase{"say again", CommandKind::repeat},
    Phrase{"more", CommandKind::more},
    Phrase{"tell me more", CommandKind::more},
    Phrase{"brief", CommandKind::brief},
    Phrase{"detailed", CommandKind::detailed},
    Phrase{"normal", CommandKind::normal},
    Phrase{"in meters", CommandKind::metres},
    Phrase{"in feet", CommandKind::feet},
    Phrase{"in steps", CommandKind::steps},
    Phrase{"louder", CommandKind::louder},
    Phrase{"quieter", CommandKind::quieter},
    Phrase{"faster", CommandKind::faster},
    Phrase{"slower", CommandKind::slower},
    // "help" alone is short for a recogniser in noise; the longer forms are what it hears best.
    Phrase{"help", CommandKind::help},
    Phrase{"help me", CommandKind::help},
    Phrase{"what can i say", CommandKind::help},
};

// The answers to a confirmation ("Find the desk?"): in the grammar only while one is asked.
constexpr std::array kAnswers{Phrase{"yes", CommandKind::yes}, Phrase{"no", CommandKind::no}};

struct ObjectWord {
  std::string_view word;
  std::string_view class_name;  // hida::kClasses spelling
};

// What people call the ScanNet classes. The wall is findable ("find the wall": a wall to trail
// along). The floor is not: it is where the wearer stands, and as a grammar word it took "door",
// which people do ask for (`hida bench voice` heard "find the door" far less with it).
constexpr std::array kObjectWords{
    ObjectWord{"wall", "wall"},
    ObjectWord{"cabinet", "cabinet"},
    ObjectWord{"cupboard", "cabinet"},
    ObjectWord{"wardrobe", "cabinet"},
    ObjectWord{"closet", "cabinet"},
    ObjectWord{"dresser", "cabinet"},
    ObjectWord{"bed", "bed"},
    ObjectWord{"chair", "chair"},
    ObjectWord{"seat", "chair"},
    ObjectWord{"stool", "chair"},
    ObjectWord{"armchair", "chair"},
    ObjectWord{"sofa", "sofa"},
    ObjectWord{"couch", "sofa"},
    ObjectWord{"table", "table"},
    ObjectWord{"door", "door"},
    ObjectWord{"doorway", "door"},
    ObjectWord{"exit", "door"},
    ObjectWord{"window", "window"},
    ObjectWord{"bookshelf", "bookshelf"},
    ObjectWord{"bookcase", "bookshelf"},
    ObjectWord{"shelf", "bookshelf"},
    ObjectWord{"picture", "picture"},
    ObjectWord{"painting", "picture"},
    ObjectWord{"poster", "picture"},
    ObjectWord{"counter", "counter"},
    // "desk" alone is heard as "bed" (its /s k/ is masked in noise); the two-word names are
    // heard. A grammar prior does not rescue it: JSGF weights that leave "bed" usable change
    // nothing, and the acoustic margin is far larger than any prior that keeps the other word.
    ObjectWord{"desk", "desk"},
    ObjectWord{"office desk", "desk"},
    ObjectWord{"writing desk", "desk"},
    ObjectWord{"computer desk", "desk"},
    ObjectWord{"curtain", "curtain"},
    ObjectWord{"curtains", "curtain"},
    ObjectWord{"fridge", "refrigerator"},
    ObjectWord{"refrigerator", "refrigerator"},
    ObjectWord{"shower curtain", "shower curtain"},
    ObjectWord{"shower", "shower curtain"},
    ObjectWord{"toilet", "toilet"},
    ObjectWord{"sink", "sink"},
    ObjectWord{"basin", "sink"},
    ObjectWord{"bathtub", "bathtub"},
    ObjectWord{"bath", "bathtub"},
    ObjectWord{"tub", "bathtub"},
    ObjectWord{"furniture", "otherfurniture"},
};

constexpr std::array<std::string_view, 10> kNumbers{"one", "two",   "three", "four", "five",
                                                    "six", "seven", "eight", "nine", "ten"};
constexpr std::array<std::string_view, 2> kFindLeads{"find", "where is"};

// Lower case, letters/digits/'.' kept, and a '-' that starts a token (a typed "-5" must stay
// negative, not become 5); everything else a single space.
std::vector<std::string> tokenize(std::string_view text) {
  std::vector<std::string> tokens;
  std::string cur;
  for (char c : text) {
    unsigned char u = static_cast<unsigned char>(c);
    if (std::isalnum(u) || (c == '-' && cur.empty()) ||
        (c == '.' && !cur.empty() && std::isdigit(static_cast<unsigned char>(cur.back())))) {
      cur += static_cast<char>(std::tolower(u));
    } else if (!cur.empty()) {
      tokens.push_back(cur);
      cur.clear();
    }
  }
  if (!cur.empty()) tokens.push_back(cur);
  // "please" is politeness, not meaning; a dash on its own is punctuation.
  std::erase(tokens, std::string("please"));
  std::erase(tokens, std::string("-"));
  return tokens;
}

std::string join(const std::vector<std::string>& tokens, size_t from, size_t to) {
  std::string s;
  for (size_t i = from; i < to; ++i) {
    if (!s.empty()) s += ' ';
    s += tokens[i];
  }
  return s;
}

// "three" or "3" or "2.5" -> metres; <= 0 when not a number.
double parse_number(const std::string& token) {
  for (size_t i = 0; i < kNumbers.size(); ++i)
    if (token == kNumbers[i]) return double(i + 1);
  char* end = nullptr;
  double v = std::strtod(token.c_str(), &end);
  if (end == token.c_str() || *end != '\0' || !std::isfinite(v)) return -1;
  return v;
}

std::string grammar_alternatives(auto&& words) {
  std::string s;
  for (std::string_view w : words) {
    if (!s.empty()) s += " | ";
    s += w;
  }
  return s;
}

}  // namespace

const char* command_name(CommandKind kind) {
  switch (kind) {
    case CommandKind::unknown: return "unknown";
    case CommandKind::start_scan: return "start_scan";
    case CommandKind::stop: return "stop";
    case CommandKind::find: return "find";
    case CommandKind::obstacles: return "obstacles";
    case CommandKind::set_range: return "set_range";
    case CommandKind::repeat: return "repeat";
    case CommandKind::more: return "more";
    case CommandKind::brief: return "brief";
    case CommandKind::normal: return "normal";
    case CommandKind::detailed: return "detailed";
    case CommandKind::metres: return "metres";
    case CommandKind::feet: return "feet";
    case CommandKind::steps: return "steps";
    case CommandKind::louder: return "louder";
    case CommandKind::quieter: return "quieter";
    case CommandKind::faster: return "faster";
    case CommandKind::slower: return "slower";
    case CommandKind::set_rate: return "set_rate";
    case CommandKind::help: return "help";
    case CommandKind::yes: return "yes";
    case CommandKind::no: return "no";
  }
  return "unknown";
}

UserCommand parse_command(std::string_view text) {
  const std::vector<std::string> t = tokenize(text);
  UserCommand cmd;
  if (t.empty()) return cmd;
  const std::string all = join(t, 0, t.size());
  for (std::span<const Phrase> table :
       {std::span<const Phrase>(kPhrases), std::span<const Phrase>(kAnswers)})
    for (const Phrase& p : table)
      if (all == p.words) {
        cmd.kind = p.kind;
        return cmd;
      }
  // find [the|a|an] <object>  |  where is [the|a|an] <object>
  for (std::string_view lead : kFindLeads) {
    const std::string prefix = std::string(lead) + " ";
    if (!all.starts_with(prefix)) continue;
    std::string object = all.substr(prefix.size());
    for (std::string_view article : {"the ", "a ", "an "})
      if (object.starts_with(article)) object = object.substr(article.size());
    for (const ObjectWord& o : kObjectWords)
      if (object == o.word) {
        cmd.kind = CommandKind::find;
        cmd.class_index = *class_from_name(o.class_name);
        return cmd;
      }
    return cmd;
  }
  // set rate <words per minute>: typed only (hidactl set rate 200); spoken, "faster" / "slower"
  if (t.size() == 3 && t[0] == "set" && t[1] == "rate") {
    const double v = parse_number(t[2]);
    if (v > 0 && v < 100000) {
      cmd.kind = CommandKind::set_rate;
      cmd.rate_wpm = int(std::lround(v));
    }
    return cmd;
  }
  // set units <metres | feet | steps>: typed (hidactl set units feet); spoken, "in feet"
  if (t.size() == 3 && t[0] == "set" && t[1] == "units") {
    constexpr std::pair<std::string_view, CommandKind> kUnits[] = {
        {"metres", CommandKind::metres}, {"meters", CommandKind::metres},
        {"metric", CommandKind::metres}, {"feet", CommandKind::feet},
        {"foot", CommandKind::feet},     {"steps", CommandKind::steps},
        {"step", CommandKind::steps}};
    for (const auto& [word, kind] : kUnits)
      if (t[2] == word) cmd.kind = kind;
    return cmd;
  }
  // set range <n> [meter | meters | metres | m]
  if (t.size() >= 3 && t.size() <= 4 && t[0] == "set" && t[1] == "range") {
    const double v = parse_number(t[2]);
    const bool unit_ok = t.size() == 3 || t[3] == "meter" || t[3] == "meters" || t[3] == "metres" ||
                         t[3] == "metre" || t[3] == "m";
    if (v > 0 && v <= 10 && unit_ok) {
      cmd.kind = CommandKind::set_range;
      cmd.range_m = v;
    }
  }
  return cmd;
}

std::string command_grammar(const UserCommand& except, bool answers) {
  std::vector<std::string_view> simple, objects, numbers;
  for (const Phrase& p : kPhrases)
    if (p.kind != except.kind) simple.push_back(p.words);
  for (const ObjectWord& o : kObjectWords)
    if (except.kind != CommandKind::find || *class_from_name(o.class_name) != except.class_index)
      objects.push_back(o.word);
  for (size_t i = 0; i < kNumbers.size(); ++i)
    if (except.kind != CommandKind::set_range || double(i + 1) != except.range_m)
      numbers.push_back(kNumbers[i]);
  std::string g = "#JSGF V1.0;\ngrammar hida;\n";
  if (answers)
    for (const Phrase& p : kAnswers)
      if (p.kind != except.kind) simple.push_back(p.words);
  g += "public <command> = <simple> | <find> | <range>;\n";
  g += "<simple> = " + grammar_alternatives(simple) + ";\n";
  g += "<find> = (" + grammar_alternatives(kFindLeads) + ") [the] <object>;\n";
  g += "<object> = " + grammar_alternatives(objects) + ";\n";
  g += "<range> = set range <number> [meter | meters];\n";
  g += "<number> = " + grammar_alternatives(numbers) + ";\n";
  return g;
}

std::vector<std::string> command_phrases() {
  std::vector<std::string> out;
  for (const Phrase& p : kPhrases) out.emplace_back(p.words);
  for (const ObjectWord& o : kObjectWords) out.push_back("find the " + std::string(o.word));
  for (std::string_view n : kNumbers) out.push_back("set range " + std::string(n) + " meters");
  return out;
}

std::string command_words(const UserCommand& c) {
  switch (c.kind) {
    case CommandKind::find:
      for (const ObjectWord& o : kObjectWords)
        if (*class_from_name(o.class_name) == c.class_index)
          return "find the " + std::string(o.word);
      return "";
    case CommandKind::set_range: {
      const double whole = std::round(c.range_m);
      if (whole != c.range_m || whole < 1 || whole > double(kNumbers.size())) return "";
      return "set range " + std::string(kNumbers[size_t(whole) - 1]) +
             (whole == 1 ? " meter" : " meters");
    }
    default:
      for (std::span<const Phrase> table :
           {std::span<const Phrase>(kPhrases), std::span<const Phrase>(kAnswers)})
        for (const Phrase& p : table)
          if (p.kind == c.kind) return std::string(p.words);
      return "";
  }
}

}  // namespace hida::voice
