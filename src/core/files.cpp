#include "hida/core/files.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "hida/core/error.hpp"

namespace hida {

std::vector<uint8_t> read_binary_file(const std::string& path, uint64_t max_bytes) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer; regular files ignore it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) fail("%s: cannot open: %s", path.c_str(), std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    fail("%s: not a regular file (a device, FIFO or folder is never read as data)", path.c_str());
  }
  if (uint64_t(st.st_size) > max_bytes) {
    ::close(fd);
    fail("%s: %llu bytes, more than the %llu this reader accepts", path.c_str(), (unsigned long long)st.st_size,
         (unsigned long long)max_bytes);
  }
  // Exactly the size fstat gave: a file that grows meanwhile is read as it was, one that
  // shrinks is an error, so the allocation is bounded before the first byte is read.
  std::vector<uint8_t> data(size_t(st.st_size));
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

void write_file_atomically(const std::string& path, const std::function<void(std::FILE*)>& write) {
  std::string tmp = path + ".tmp.XXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) fail("%s: cannot create a temp file beside it: %s", path.c_str(), std::strerror(errno));
  ::fchmod(fd, 0644);
  std::FILE* f = ::fdopen(fd, "wb");
  if (!f) {
    ::close(fd);
    ::unlink(tmp.c_str());
    fail("%s: fdopen failed", path.c_str());
  }
  try {
    write(f);
  } catch (...) {
    std::fclose(f);
    ::unlink(tmp.c_str());
    throw;
  }
  // A full disk often shows only at flush or fsync: check both before the rename.
  const bool ok = std::fflush(f) == 0 && !std::ferror(f) && ::fsync(fd) == 0;
  const int err = errno;
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    ::unlink(tmp.c_str());
    fail("%s: write failed: %s", path.c_str(), std::strerror(ok ? errno : err));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    fail("%s: rename failed: %s", path.c_str(), std::strerror(e));
  }
}

void write_text_file_atomically(const std::string& path, const std::string& text) {
  write_file_atomically(path, [&](std::FILE* f) {
    if (std::fwrite(text.data(), 1, text.size(), f) != text.size()) fail("%s: short write", path.c_str());
  });
}

}  // namespace hida
