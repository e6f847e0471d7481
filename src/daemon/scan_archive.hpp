// The saved scans of hidad: ScanStore's folders filled with what a scan produced. Shared by the
// tracking thread (a scan interrupted by shutdown, or one perception had no room for) and the
// perception worker, so every save holds one lock.
#pragma once

#include <functional>
#include <mutex>
#include <optional>
#include <string>

#include "hida/daemon/daemon.hpp"
#include "scan.hpp"

namespace hida::daemon {

class ScanArchive {
 public:
  // `notice` gets what the wearer must hear about storage ("Scan not saved: storage full.").
  ScanArchive(const Settings& settings, std::function<void(const std::string&)> notice);
  // Cloud, trajectory, top view and summary.json of a segmented scan; the obstacles and top view
  // as seen from where the scan began, within `range_m`. Returns the id, or nullopt (logged).
  std::optional<int> save_scene(const Scene& scene, const MapJob& job, double range_m);
  // The fused map as it is, with why it was not segmented.
  void save_unprocessed(const MapJob& job, const char* why);
  // "ID DIR BYTES" per scan, oldest first, or "no saved scans".
  std::string list_text() const;
  // The same scans as one line of JSON, an array (empty when there are none): for each its id,
  // path, bytes, saved_utc, files and segmented (docs/ARCHITECTURE.md, "Control socket").
  std::string list_json() const;
  std::optional<SavedScan> find(int id) const;
  // Whether scans keep their raw stream, and the folder the tracking thread writes the `n`th one
  // into until the scan is saved (a temp folder of the store, removed at start if left over).
  bool keeps_raw() const { return keep_raw_scans_ > 0; }
  std::string raw_staging_dir(int n) const;

 private:
  mutable std::mutex mutex_;
  const std::string root_;
  const int keep_raw_scans_;
  ScanStore store_;
  std::function<void(const std::string&)> notice_;
};

}  // namespace hida::daemon
