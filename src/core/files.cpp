#include "hida/core/files.hpp"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <filesystem>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "hida/core/error.hpp"

namespace hida {

int open_regular_file(const std::string& path, uint64_t& size) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer; regular files ignore it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) fail("%s: cannot open: %s", path.c_str(), std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    fail("%s: not a regular file (a device, FIFO or folder is never read as data)", path.c_str());
  }
  size = uint64_t(st.st_size);
  return fd;
}

std::vector<uint8_t> read_binary_file(const std::string& path, uint64_t max_bytes) {
  uint64_t size = 0;
  const int fd = open_regular_file(path, size);
  if (size > max_bytes) {
    ::close(fd);
    fail("%s: %llu bytes, more than the %llu this reader accepts", path.c_str(),
         (unsigned long long)size, (unsigned long long)max_bytes);
  }
  // Exactly the size fstat gave: a file that grows meanwhile is read as it was, one that
  // shrinks is an error, so the allocation is bounded before the first byte is read.
  std::vector<uint8_t> data(static_cast<size_t>(size));
  size_t got = 0;
  while (got < data.size()) {
    const ssize_t n = ::pread(fd, data.data() + got, data.size() - got, off_t(got));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int e = errno;
      ::close(fd);
      if (n == 0) fail("%s: shrank to %zu bytes while being read", path.c_str(), got);
      fail("%s: read error: %s", path.c_str(), std::strerror(e));
    }
    got += size_t(n);
  }
  ::close(fd);
  return data;
}

std::string read_text_file(const std::string& path, uint64_t max_bytes) {
  const auto bytes = read_binary_file(path, max_bytes);
  return std::string(bytes.begin(), bytes.end());
}

namespace {

bool is_full(int err) { return err == ENOSPC || err == EDQUOT; }

// Throws StorageFull for a full disk (named as such), hida::Error otherwise.
[[noreturn]] void fail_write(const std::string& path, const char* what, int err) {
  if (is_full(err))
    throw StorageFull(
        strprintf("%s: storage full: %s: %s", path.c_str(), what, std::strerror(err)));
  fail("%s: %s: %s", path.c_str(), what, std::strerror(err));
}

// The mode a plain creat() would give: 0666 less the process umask (systemd's UMask=), which
// mkstemp's fixed 0600 would otherwise replace. Read from /proc, not by umask(0) and back: that
// would widen, for a moment, every file other threads create.
mode_t created_file_mode() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("Umask:", 0) == 0)
      return 0666 & ~mode_t(std::strtoul(line.c_str() + 6, nullptr, 8));
  return 0644;  // kernels before 4.7 do not show it: the usual umask 022
}

}  // namespace

void write_file_atomically(const std::string& path, const std::function<void(std::FILE*)>& write,
                           Sync sync) {
  std::string tmp = path + ".tmp.XXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) fail_write(path, "cannot create a temp file beside it", errno);
  ::fchmod(fd, created_file_mode());
  std::FILE* f = ::fdopen(fd, "wb");
  if (!f) {
    ::close(fd);
    ::unlink(tmp.c_str());
    fail("%s: fdopen failed", path.c_str());
  }
  try {
    write(f);
  } catch (const Error& e) {
    // The writer's own "short write" does not say why: a full disk is told apart.
    const int err = errno;
    const bool full = std::ferror(f) && is_full(err);
    std::fclose(f);
    ::unlink(tmp.c_str());
    if (full && !dynamic_cast<const StorageFull*>(&e))
      throw StorageFull(std::string(e.what()) + ": " + std::strerror(err));
    throw;
  } catch (...) {
    std::fclose(f);
    ::unlink(tmp.c_str());
    throw;
  }
  // A full disk often shows only at flush or fsync: check both before the rename.
  const bool ok =
      std::fflush(f) == 0 && !std::ferror(f) && (sync == Sync::later || ::fsync(fd) == 0);
  const int err = errno;
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    const int why = ok ? errno : err;
    ::unlink(tmp.c_str());
    fail_write(path, "write failed", why);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    fail("%s: rename failed: %s", path.c_str(), std::strerror(e));
  }
}

void write_text_file_atomically(const std::string& path, const std::string& text) {
  write_file_atomically(path, [&](std::FILE* f) {
    if (std::fwrite(text.data(), 1, text.size(), f) != text.size())
      fail("%s: short write", path.c_str());
  });
}

std::string resolve_data_path(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty() || fs::path(path).is_absolute() || fs::exists(path)) return path;
  const fs::path installed = fs::path(HIDA_DATA_DIR) / path;
  return fs::exists(installed) ? installed.string() : path;
}

void sync_file_system(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) fail_write(dir, "cannot open to sync", errno);
  const bool ok = ::syncfs(fd) == 0;
  const int err = errno;
  ::close(fd);
  if (!ok) fail_write(dir, "sync failed", err);
}

}  // namespace hida
