#include <algorithm>
#include <filesystem>
#include <system_error>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/log.hpp"
#include "hida/daemon/daemon.hpp"

namespace hida::daemon {

namespace fs = std::filesystem;

namespace {
uint64_t folder_bytes(const fs::path& dir) {
  uint64_t n = 0;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(dir, ec))
    if (e.is_regular_file(ec)) n += e.file_size(ec);
  return n;
}

// Saved scans are folders named by a decimal id of at most 9 digits; anything else (temp folders
// start with '.') is not a scan. Every id the store hands out stays within that, so every saved
// scan is listed.
constexpr int kMaxScanId = 999'999'999;

std::optional<int> scan_id(const fs::path& p) {
  const std::string name = p.filename().string();
  if (name.empty() || name.size() > 9 || !std::all_of(name.begin(), name.end(), ::isdigit))
    return std::nullopt;
  return std::stoi(name);
}

void remove_scan(const SavedScan& s, const char* why) {
  std::error_code ec;
  fs::remove_all(s.dir, ec);
  log::info("scans: deleted old scan %d (%llu bytes): %s", s.id, (unsigned long long)s.bytes, why);
}
}  // namespace

ScanStore::ScanStore(std::string root, int max_count, uint64_t max_bytes)
    : root_(std::move(root)), max_count_(max_count), max_bytes_(max_bytes) {
  std::error_code ec;
  fs::create_directories(root_, ec);
  if (ec) fail("%s: cannot create the scan folder: %s", root_.c_str(), ec.message().c_str());
  // Leftovers of a save that a power cut interrupted.
  for (const auto& e : fs::directory_iterator(root_, ec))
    if (e.path().filename().string().rfind(".tmp-", 0) == 0) {
      log::notice("scans: removing unfinished save %s", e.path().c_str());
      fs::remove_all(e.path(), ec);
    }
}

std::vector<SavedScan> ScanStore::list() const {
  std::vector<SavedScan> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(root_, ec))
    if (auto id = scan_id(e.path()); id && e.is_directory(ec))
      out.push_back({*id, e.path().string(), folder_bytes(e.path())});
  std::sort(out.begin(), out.end(),
            [](const SavedScan& a, const SavedScan& b) { return a.id < b.id; });
  return out;
}

std::optional<SavedScan> ScanStore::find(int id) const {
  for (const SavedScan& s : list())
    if (s.id == id) return s;
  return std::nullopt;
}

// Renames the saved scans to 1..n, oldest first, when the next id would leave the 9 digits
// (a folder named 999999999 put there by hand): order and contents stay as they were.
int ScanStore::next_id() {
  auto scans = list();
  if (!scans.empty() && scans.back().id >= kMaxScanId) {
    log::notice("scans: ids reached %d, renumbering the %zu saved scans from 1", scans.back().id,
                scans.size());
    for (size_t k = 0; k < scans.size(); ++k) {
      const fs::path to = fs::path(root_) / std::to_string(k + 1);
      if (scans[k].id == int(k + 1)) continue;
      std::error_code ec;
      fs::rename(scans[k].dir, to, ec);  // ids only shrink, so `to` is free or a non-scan
      if (ec)
        fail("%s: cannot renumber scan %d: %s", root_.c_str(), scans[k].id, ec.message().c_str());
    }
    scans = list();
  }
  int id = scans.empty() ? 1 : scans.back().id + 1;
  // A file (not a folder) with a scan's name is not a scan, but would block the rename.
  std::error_code ec;
  while (id < kMaxScanId && fs::exists(fs::path(root_) / std::to_string(id), ec)) ++id;
  return id;
}

void ScanStore::write_scan(int id, const std::function<void(const std::string& dir)>& write) {
  const fs::path tmp = fs::path(root_) / (".tmp-" + std::to_string(id));
  const fs::path final_dir = fs::path(root_) / std::to_string(id);
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  if (ec == std::errc::no_space_on_device)
    throw StorageFull(strprintf("%s: storage full: cannot create %s", root_.c_str(), tmp.c_str()));
  if (ec) fail("%s: cannot create %s: %s", root_.c_str(), tmp.c_str(), ec.message().c_str());
  try {
    write(tmp.string());
    fs::rename(tmp, final_dir);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
}

SavedScan ScanStore::save(const std::function<void(const std::string& dir)>& write) {
  prune();  // what is over the bounds already (bounds lowered by a reload) goes before the write
  const int id = next_id();
  int removed = 0;
  for (;;) {
    try {
      write_scan(id, write);
      break;
    } catch (const StorageFull& e) {
      // A full disk: the oldest scans make room for the new one, one at a time, until it fits or
      // only the newest saved scan is left, which is kept: a scan too big for the disk must not
      // cost every scan already saved.
      const auto scans = list();
      if (scans.size() <= 1) throw StorageFull(strprintf("scan %d not saved: %s", id, e.what()));
      remove_scan(scans.front(), "storage full");
      ++removed;
    } catch (const std::exception& e) { fail("scan %d not saved: %s", id, e.what()); }
  }
  prune();
  const fs::path final_dir = fs::path(root_) / std::to_string(id);
  return {id, final_dir.string(), folder_bytes(final_dir), removed};
}

void ScanStore::prune() {
  auto scans = list();
  uint64_t total = 0;
  for (const auto& s : scans) total += s.bytes;
  size_t first = 0;
  // The newest scan is kept whatever its size: the wearer's last result is never deleted by a
  // bound (only a full disk makes room for a newer one).
  while (scans.size() - first > 1 &&
         (int(scans.size() - first) > max_count_ || total > max_bytes_)) {
    remove_scan(scans[first], "over the count or size bound");
    total -= scans[first].bytes;
    ++first;
  }
}

}  // namespace hida::daemon
