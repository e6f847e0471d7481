#include "control_protocol.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/core/json_text.hpp"
#include "hida/core/labels.hpp"

namespace hida::daemon {

namespace {

// The four most frequent classes of a scene: "3 chairs, 2 desks, a table and a door".
std::string class_list(const std::vector<Instance>& instances) {
  std::map<int, int> counts;
  for (const Instance& i : instances) ++counts[i.class_index];
  std::vector<std::pair<int, int>> sorted(counts.begin(), counts.end());
  std::sort(sorted.begin(), sorted.end(), [](auto a, auto b) { return a.second > b.second; });
  std::string out;
  const size_t shown = std::min<size_t>(sorted.size(), 4);
  for (size_t k = 0; k < shown; ++k) {
    auto [c, n] = sorted[k];
    const std::string name(kClasses[size_t(c)].name);
    std::string item;
    if (name == "otherfurniture")
      item = n == 1 ? "a piece of furniture" : std::to_string(n) + " pieces of furniture";
    else if (n == 1) item = "a " + name;
    else if (name == "bookshelf") item = std::to_string(n) + " bookshelves";
    else item = std::to_string(n) + " " + name + "s";
    if (!out.empty()) out += k + 1 == shown ? " and " : ", ";
    out += item;
  }
  return out;
}

}  // namespace

std::string status_text(const StatusView& v) {
  const TrackingSnapshot& s = v.tracking;
  nlohmann::json j;
  j["state"] = voice::state_name(v.state);
  j["perception_busy"] = v.perception_busy;
  const auto [rss, peak] = cli::process_memory();
  j["memory_mb"] = {{"resident", std::lround(rss)}, {"peak", std::lround(peak)}};
  j["frames"] = s.frames;
  j["fps"] = s.fps;
  j["dropped_frames"] = s.dropped;
  j["tracking"] = {{"lost", s.quality.lost},
                   {"inlier_share", s.quality.inlier_share},
                   {"residual_m", s.quality.residual_m},
                   {"coverage_sectors", s.coverage.count()}};
  j["model"] = v.model;
  if (v.scene) {
    j["last_scene"] = {{"instances", v.scene->segmentation.instances.size()},
                       {"objects", class_list(v.scene->segmentation.instances)},
                       {"saved_scan", v.saved_scan}};
  }
  return json_text(j) + "\n";
}

std::string control_reply(const std::string& line, const ControlHandlers& h) {
  const auto space = line.find(' ');
  const std::string verb = line.substr(0, space);
  const std::string rest = space == std::string::npos ? "" : line.substr(space + 1);
  if (verb == "status") return status_text(h.status());
  if (verb == "scans") return rest == "json" ? h.archive->list_json() : h.archive->list_text();
  if (verb == "export") {
    int id = 0;
    if (std::sscanf(rest.c_str(), "%d", &id) != 1) return "error: usage: export N\n";
    const auto s = h.archive->find(id);
    if (!s) return strprintf("error: no saved scan %d\n", id);
    std::string out;
    for (const auto& e : std::filesystem::directory_iterator(s->dir))
      out += e.path().string() + "\n";
    return out;
  }
  // "say find a chair" is the typed twin of saying it; "set verbosity brief" of saying "brief".
  std::string words = verb == "say" ? rest : line;
  if (verb == "set" && rest.rfind("verbosity ", 0) == 0) words = rest.substr(10);
  const voice::UserCommand command = voice::parse_command(words);
  if (command.kind == voice::CommandKind::unknown)
    return "error: unknown command '" + line + "' (try: status, scans, export N, say help)\n";
  return h.command(command) + "\n";
}

}  // namespace hida::daemon
