#include <algorithm>
#include <filesystem>
#include <system_error>

#include "hida/core/error.hpp"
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

// Saved scans are folders named by a decimal id; anything else (temp folders start with '.')
// is not a scan.
std::optional<int> scan_id(const fs::path& p) {
  const std::string name = p.filename().string();
  if (name.empty() || name.size() > 9 || !std::all_of(name.begin(), name.end(), ::isdigit)) return std::nullopt;
  return std::stoi(name);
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
  std::sort(out.begin(), out.end(), [](const SavedScan& a, const SavedScan& b) { return a.id < b.id; });
  return out;
}

std::optional<SavedScan> ScanStore::find(int id) const {
  for (const SavedScan& s : list())
    if (s.id == id) return s;
  return std::nullopt;
}

SavedScan ScanStore::save(const std::function<void(const std::string& dir)>& write) {
  const auto existing = list();
  const int id = existing.empty() ? 1 : existing.back().id + 1;
  const fs::path tmp = fs::path(root_) / (".tmp-" + std::to_string(id));
  const fs::path final_dir = fs::path(root_) / std::to_string(id);
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  if (ec) fail("%s: cannot create %s: %s", root_.c_str(), tmp.c_str(), ec.message().c_str());
  try {
    write(tmp.string());
    fs::rename(tmp, final_dir);
  } catch (const std::exception& e) {
    fs::remove_all(tmp, ec);
    fail("scan %d not saved: %s", id, e.what());
  }
  prune();
  return {id, final_dir.string(), folder_bytes(final_dir)};
}

void ScanStore::prune() {
  auto scans = list();
  uint64_t total = 0;
  for (const auto& s : scans) total += s.bytes;
  size_t first = 0;
  // Keep the newest scan whatever its size: the wearer's last result is never deleted.
  while (scans.size() - first > 1 &&
         (int(scans.size() - first) > max_count_ || total > max_bytes_)) {
    std::error_code ec;
    fs::remove_all(scans[first].dir, ec);
    log::info("scans: deleted old scan %d (%llu bytes)", scans[first].id,
              (unsigned long long)scans[first].bytes);
    total -= scans[first].bytes;
    ++first;
  }
}

}  // namespace hida::daemon
