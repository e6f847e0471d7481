// The wearer's words for a request, typed or recognised: "find the couch", "where is the
// fridge", "obstacles", "more", "repeat"; everyday names and plurals mapped to the benchmark's
// classes. What HIDA says back is hida::wording's.
#include <algorithm>
#include <cctype>
#include <sstream>

#include "hida/core/labels.hpp"
#include "hida/guidance/guidance.hpp"

namespace hida::guidance {

namespace {

std::string normalise(std::string_view text) {
  std::string out;
  for (char ch : text) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (std::isalpha(c)) out += static_cast<char>(std::tolower(c));
    else if (!out.empty() && out.back() != ' ') out += ' ';
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

std::vector<std::string> split_words(const std::string& s) {
  std::vector<std::string> words;
  std::istringstream in(s);
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

std::string join(const std::vector<std::string>& words, size_t from, size_t to) {
  std::string out;
  for (size_t i = from; i < to; ++i) out += (out.empty() ? "" : " ") + words[i];
  return out;
}

struct Synonym {
  std::string_view spoken, benchmark_name;
};
// Everyday words for the benchmark classes (singular; plurals are reduced before lookup).
constexpr Synonym kSynonyms[] = {
    {"couch", "sofa"},
    {"settee", "sofa"},
    {"loveseat", "sofa"},
    {"fridge", "refrigerator"},
    {"freezer", "refrigerator"},
    {"bookcase", "bookshelf"},
    {"book shelf", "bookshelf"},
    {"shelf", "bookshelf"},
    {"shelving", "bookshelf"},
    {"seat", "chair"},
    {"stool", "chair"},
    {"armchair", "chair"},
    {"cupboard", "cabinet"},
    {"wardrobe", "cabinet"},
    {"dresser", "cabinet"},
    {"drawer", "cabinet"},
    {"chest of drawer", "cabinet"},
    {"nightstand", "cabinet"},
    {"closet", "cabinet"},
    {"worktop", "counter"},
    {"countertop", "counter"},
    {"drape", "curtain"},
    {"blind", "curtain"},
    {"shower", "shower curtain"},
    {"loo", "toilet"},
    {"wc", "toilet"},
    {"lavatory", "toilet"},
    {"basin", "sink"},
    {"washbasin", "sink"},
    {"wash basin", "sink"},
    {"bath", "bathtub"},
    {"tub", "bathtub"},
    {"bath tub", "bathtub"},
    {"doorway", "door"},
    {"exit", "door"},
    {"painting", "picture"},
    {"poster", "picture"},
    {"photo", "picture"},
    {"workstation", "desk"},
    {"furniture", "otherfurniture"},
};

int lookup_phrase(const std::string& phrase) {
  if (auto c = class_from_name(phrase)) return *c;
  for (const Synonym& s : kSynonyms)
    if (s.spoken == phrase) return *class_from_name(s.benchmark_name);
  return -1;
}

// "shelves" -> "shelf", "couches" -> "couch", "chairs" -> "chair".
std::vector<std::string> singulars(const std::string& w) {
  std::vector<std::string> out{w};
  auto ends = [&](std::string_view suf) { return w.size() > suf.size() + 1 && w.ends_with(suf); };
  if (ends("ves")) out.push_back(w.substr(0, w.size() - 3) + "f");
  if (ends("ies")) out.push_back(w.substr(0, w.size() - 3) + "y");
  if (ends("es")) out.push_back(w.substr(0, w.size() - 2));
  if (ends("s")) out.push_back(w.substr(0, w.size() - 1));
  return out;
}

}  // namespace

std::vector<std::string> request_words(std::string_view text) {
  return split_words(normalise(text));
}

int class_from_spoken(std::string_view text) {
  std::vector<std::string> words = request_words(text);
  constexpr std::string_view kFillers[] = {"a",  "an",      "the",     "my",   "some",  "any",
                                           "me", "nearest", "closest", "next", "please"};
  std::erase_if(words, [&](const std::string& w) {
    return std::find(std::begin(kFillers), std::end(kFillers), w) != std::end(kFillers);
  });
  // The whole phrase first ("shower curtain", "chest of drawers"), then shorter tails: the head
  // noun of "office chair" or "kitchen counter" is its last word.
  for (size_t from = 0; from < words.size(); ++from) {
    std::vector<std::string> tail(words.begin() + from, words.end());
    for (const std::string& last : singulars(tail.back())) {
      tail.back() = last;
      if (int c = lookup_phrase(join(tail, 0, tail.size())); c >= 0) return c;
    }
  }
  return -1;
}

Request parse_request(std::string_view text) {
  const std::string s = normalise(text);
  const std::vector<std::string> words = split_words(s);
  Request r;
  if (words.empty()) return r;
  auto has = [&](std::string_view w) {
    return std::find(words.begin(), words.end(), w) != words.end();
  };
  if (has("repeat") || s == "again" || s == "say again" || s == "say that again") {
    r.kind = Request::Kind::repeat;
  } else if (has("more") || s == "continue" || s == "next" || s == "go on") {
    r.kind = Request::Kind::more;
  } else if (words[0] == "find" || words[0] == "locate" || words[0] == "search" ||
             (words[0] == "look" && words.size() > 2 && words[1] == "for") ||
             (words[0] == "where" && words.size() > 2)) {
    size_t from = words[0] == "look" ? 2 : 1;
    while (from < words.size() && (words[from] == "is" || words[from] == "are" ||
                                   words[from] == "s" || words[from] == "for"))
      ++from;
    r.kind = Request::Kind::find;
    r.name = join(words, from, words.size());
    if (r.name.empty()) r.kind = Request::Kind::unknown;
  } else if (has("obstacle") || has("obstacles") || has("around") || has("free") || has("way") ||
             has("avoid") || has("go")) {
    r.kind = Request::Kind::obstacles;
  }
  return r;
}

}  // namespace hida::guidance
