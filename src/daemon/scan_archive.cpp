#include "scan_archive.hpp"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/json_text.hpp"
#include "hida/core/labels.hpp"
#include "hida/core/log.hpp"
#include "hida/wording/wording.hpp"

namespace hida::daemon {

namespace fs = std::filesystem;

namespace {

// The cloud in ScanNet's class colours, for a viewer that shows only colour (cloud.ply keeps the
// labels themselves).
PointCloud coloured_by_class(const PointCloud& labelled) {
  PointCloud out;
  out.xyz = labelled.xyz;
  out.rgb.resize(labelled.xyz.size(), kUnlabelledColour);
  for (size_t i = 0; i < labelled.semantic.size() && i < out.rgb.size(); ++i)
    if (const int c = class_from_nyu40(labelled.semantic[i]); c >= 0)
      out.rgb[i] = kClassColours[size_t(c)];
  return out;
}

// One saved scan: cloud, trajectory and summary.json; `add` writes what the kind of scan adds
// to its folder and its summary. Failures are logged: a scan that cannot be saved must not
// stop the daemon, and the store keeps what it had (ScanStore writes atomically). A full disk
// affects the wearer, who is told through `notice`.
std::optional<SavedScan> store_scan(
    ScanStore& store, const std::function<void(const std::string&)>& notice,
    const PointCloud& cloud, const MapJob& job,
    const std::function<void(const std::string&, nlohmann::json&)>& add) {
  try {
    auto saved = store.save([&](const std::string& dir) {
      write_ply(dir + "/cloud.ply", cloud);
      write_tum_trajectory(dir + "/trajectory.txt", job.trajectory);
      nlohmann::json j;
      j["points"] = cloud.size();
      j["frames"] = job.trajectory.size();
      add(dir, j);
      // Last, so that a failed write above leaves the raw folder where it was for a retry. A
      // rename in the same file system: no copy, no space needed.
      std::error_code ec;
      if (!job.raw_dir.empty() && fs::exists(job.raw_dir, ec)) {
        fs::rename(job.raw_dir, dir + "/raw", ec);
        if (ec)
          fail("cannot move the raw recording %s: %s", job.raw_dir.c_str(), ec.message().c_str());
        j["raw"] = {{"frames", job.raw.frames},
                    {"dropped", job.raw.dropped},
                    {"imu", job.raw.imu},
                    {"seconds", job.raw.seconds}};
      }
      write_text_file_atomically(dir + "/summary.json", json_text(j, 2) + "\n");
    });
    if (saved.removed_for_space > 0) {
      log::warn("scans: storage full, %d oldest scans removed to save scan %d",
                saved.removed_for_space, saved.id);
      notice(wording::kOldestScansRemoved);
    }
    return saved;
  } catch (const StorageFull& e) {
    log::error("scans: %s", e.what());
    notice(wording::kScanNotSaved);
    return std::nullopt;
  } catch (const std::exception& e) {
    log::error("scans: %s", e.what());
    return std::nullopt;
  }
}

// Only the newest `keep` scans keep raw/: older ones lose it, and stay saved.
void drop_old_raw(const ScanStore& store, int keep) {
  const auto scans = store.list();
  for (size_t k = 0; k + size_t(keep) < scans.size(); ++k) {
    const fs::path raw = fs::path(scans[k].dir) / "raw";
    std::error_code ec;
    if (!fs::exists(raw, ec)) continue;
    fs::remove_all(raw, ec);
    log::info("scans: scan %d no longer keeps its raw recording (daemon.keep_raw_scans %d)",
              scans[k].id, keep);
  }
}

// When a scan was saved: its summary.json is written once, last (an answer's top view, added
// later, changes the folder's time but not the summary's). A folder without one (put there by
// hand) has its own time. ISO 8601, UTC, to the second.
std::string saved_utc(const std::filesystem::path& dir) {
  std::error_code ec;
  auto t = std::filesystem::last_write_time(dir / "summary.json", ec);
  if (ec) t = std::filesystem::last_write_time(dir, ec);
  if (ec) return "";
  const std::time_t secs = std::chrono::system_clock::to_time_t(
      std::chrono::time_point_cast<std::chrono::system_clock::duration>(
          std::chrono::file_clock::to_sys(t)));
  std::tm utc{};
  gmtime_r(&secs, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%FT%TZ", &utc);
  return text;
}

// One scan for `scans json`: what list_text says, when it was saved, its files, and whether it
// was segmented (null when its summary cannot be read).
nlohmann::json scan_json(const SavedScan& s) {
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(s.dir, ec))
    files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  nlohmann::json segmented;
  try {
    const auto summary =
        nlohmann::json::parse(read_text_file(s.dir + "/summary.json", 16 << 20), nullptr, false);
    if (summary.is_object() && summary.contains("segmented")) segmented = summary["segmented"];
  } catch (const Error&) {}  // missing or unreadable: null
  return {{"id", s.id},       {"path", s.dir},
          {"bytes", s.bytes}, {"saved_utc", saved_utc(s.dir)},
          {"files", files},   {"segmented", segmented}};
}

}  // namespace

ScanArchive::ScanArchive(const Settings& settings, std::function<void(const std::string&)> notice)
    : root_(settings.state_dir + "/scans"),
      keep_raw_scans_(settings.keep_raw_scans),
      store_(root_, settings.max_saved_scans, uint64_t(settings.max_saved_scans_mb) << 20),
      notice_(std::move(notice)) {
  drop_old_raw(store_, keep_raw_scans_);
}

std::string ScanArchive::raw_staging_dir(int n) const {
  return root_ + "/.tmp-raw-" + std::to_string(n);
}

std::optional<int> ScanArchive::save_scene(const Scene& scene, const MapJob& job, double range_m) {
  std::lock_guard lock(mutex_);
  const auto& seg = scene.segmentation;
  const auto saved =
      store_scan(store_, notice_, seg.cloud, job, [&](const std::string& dir, nlohmann::json& j) {
        const Eigen::Isometry3d floor_from_start =
            seg.floor_from_map * (job.trajectory.empty()
                                      ? Eigen::Isometry3d::Identity()
                                      : job.trajectory.front().world_from_sensor);
        const guidance::WearerPose start = guidance::wearer_pose_from_camera(floor_from_start);
        const auto report = guidance::avoid_obstacles(scene.model, start, range_m);
        guidance::write_top_view(dir + "/topview.png", scene.model, start, &report, nullptr);
        write_ply(dir + "/classes.ply", coloured_by_class(seg.cloud));
        j["instances"] = nlohmann::json::array();
        for (const Instance& i : seg.instances)
          j["instances"].push_back({{"class", kClasses[size_t(i.class_index)].name},
                                    {"score", i.score},
                                    {"points", i.points.size()}});
        j["timing_s"] = {{"pre", seg.timing.pre_s},
                         {"backbone", seg.timing.backbone_s},
                         {"cluster", seg.timing.cluster_s},
                         {"score_nms", seg.timing.score_nms_s}};
        j["segmented"] = true;
        j["recognised"] = scene.recognised;
        j["obstacles"] = nlohmann::json::parse(guidance::to_json(scene.model, report));
        const guidance::WearerPose end = wearer_at_end(seg, job);
        j["summary"] = nlohmann::json::parse(
            guidance::summary_json(scene.model, end, wording::summary_words(scene.model, end)));
      });
  if (!saved) return std::nullopt;
  drop_old_raw(store_, keep_raw_scans_);
  log::notice("scans: saved scan %d (%llu bytes) in %s", saved->id,
              (unsigned long long)saved->bytes, saved->dir.c_str());
  return saved->id;
}

void ScanArchive::save_unprocessed(const MapJob& job, const char* why) {
  std::lock_guard lock(mutex_);
  const auto saved =
      store_scan(store_, notice_, job.map, job, [&](const std::string&, nlohmann::json& j) {
        j["segmented"] = false;
        j["why"] = why;
      });
  if (!saved) return;
  drop_old_raw(store_, keep_raw_scans_);
  log::notice("scans: saved unsegmented scan %d (%zu points): %s", saved->id, job.map.size(), why);
}

std::string ScanArchive::list_text() const {
  std::lock_guard lock(mutex_);
  std::string out;
  for (const SavedScan& s : store_.list())
    out += strprintf("%d %s %llu\n", s.id, s.dir.c_str(), (unsigned long long)s.bytes);
  return out.empty() ? "no saved scans\n" : out;
}

std::string ScanArchive::list_json() const {
  std::lock_guard lock(mutex_);
  nlohmann::json scans = nlohmann::json::array();
  for (const SavedScan& s : store_.list()) scans.push_back(scan_json(s));
  return json_text(scans) + "\n";
}

std::optional<SavedScan> ScanArchive::find(int id) const {
  std::lock_guard lock(mutex_);
  return store_.find(id);
}

}  // namespace hida::daemon
