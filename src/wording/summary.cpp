// The scan summary: the certain objects only, doors first, counted by where they are around
// the wearer ("A door behind you. Two chairs on your left, a desk ahead."). Fragments of one
// thing (a group, SceneObject::group) are counted once.
#include <algorithm>
#include <cctype>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "hida/core/labels.hpp"
#include "hida/wording/wording.hpp"
#include "wording/words.hpp"

namespace hida::wording {

using namespace guidance;  // the scene it summarises

namespace {

constexpr size_t kMostItems = 5;  // beyond this a summary is a list nobody remembers

struct Item {
  int class_index;
  const char* region;
  int count = 0;
  double nearest_m = 1e9;
};

std::string plural(int class_index, int count) {
  const std::string name(kClasses[class_index].name);
  constexpr const char* kCounts[] = {"no",  "a",     "two",   "three", "four", "five",
                                     "six", "seven", "eight", "nine",  "ten"};
  const std::string n = count <= 10 ? kCounts[count] : std::to_string(count);
  if (name == "otherfurniture") return n + (count == 1 ? " piece" : " pieces") + " of furniture";
  if (count == 1) return n + " " + name;
  if (name == "bookshelf") return n + " bookshelves";
  return n + " " + name + "s";
}

// One item per (class, region); a group's objects of one class count once, at the nearest.
std::vector<Item> certain_items(const SceneModel& scene, const WearerPose& pose, int* unsure) {
  std::map<std::pair<int, int>, int> nearest_of;  // (group, class) -> object
  std::map<std::pair<int, int>, bool> unsure_of;
  std::vector<ObjectView> views = view_objects(scene, pose);
  for (size_t k = 0; k < scene.objects.size(); ++k) {
    const SceneObject& o = scene.objects[k];
    if (o.footprint.empty() || o.class_index < 2) continue;
    const std::pair<int, int> key{o.group, o.class_index};
    if (o.certainty == Certainty::maybe) unsure_of[key] = true;
    if (o.certainty != Certainty::certain) continue;
    auto [it, added] = nearest_of.emplace(key, static_cast<int>(k));
    if (!added && views[k].distance_m < views[it->second].distance_m)
      it->second = static_cast<int>(k);
  }
  *unsure = 0;
  for (const auto& [key, any] : unsure_of) *unsure += any && !nearest_of.count(key);
  std::vector<Item> items;
  for (const auto& [key, k] : nearest_of) {
    const char* region = region_words(views[k].sector);
    const int class_index = key.second;  // a local: clang 14 cannot capture a structured binding
    auto it = std::find_if(items.begin(), items.end(), [&](const Item& i) {
      return i.class_index == class_index && i.region == region;
    });
    if (it == items.end()) it = items.insert(items.end(), Item{class_index, region});
    ++it->count;
    it->nearest_m = std::min(it->nearest_m, views[k].distance_m);
  }
  // Doors first (the way out), then the most numerous, then the nearest.
  const int door = *class_from_name("door");
  std::sort(items.begin(), items.end(), [&](const Item& a, const Item& b) {
    return std::make_tuple(a.class_index != door, -a.count, a.nearest_m) <
           std::make_tuple(b.class_index != door, -b.count, b.nearest_m);
  });
  return items;
}

std::string sentence_of(const std::vector<std::string>& parts) {
  std::string out;
  for (const std::string& p : parts) out += (out.empty() ? "" : ", ") + p;
  return capitalised(out) + ".";
}

}  // namespace

std::string summary_words(const SceneModel& scene, const WearerPose& pose) {
  int unsure = 0;
  std::vector<Item> items = certain_items(scene, pose, &unsure);
  if (items.size() > kMostItems) items.resize(kMostItems);
  const int door = *class_from_name("door");
  std::vector<std::string> doors, others;
  for (const Item& i : items)
    (i.class_index == door ? doors : others)
        .push_back(plural(i.class_index, i.count) + " " + i.region);
  std::string out;
  for (const auto* part : {&doors, &others})
    if (!part->empty()) out += (out.empty() ? "" : " ") + sentence_of(*part);
  if (out.empty()) out = "Nothing recognised for certain.";
  if (unsure > 0)
    out +=
        " Unsure of " + std::to_string(unsure) + (unsure == 1 ? " more thing." : " more things.");
  return out;
}

}  // namespace hida::wording
