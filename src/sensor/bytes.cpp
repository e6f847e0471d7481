#include "bytes.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>

#include "hida/core/files.hpp"

namespace hida::sensor {

RandomAccessFile::RandomAccessFile(const std::string& path) : name_(path) {
  fd_ = open_regular_file(path, size_);
}

RandomAccessFile::RandomAccessFile(std::span<const uint8_t> bytes, std::string name)
    : buffer_(bytes), size_(bytes.size()), name_(std::move(name)) {}

RandomAccessFile::~RandomAccessFile() {
  if (fd_ >= 0) ::close(fd_);
}

void RandomAccessFile::read(uint64_t offset, size_t n, std::vector<uint8_t>& out,
                            const char* what) const {
  if (offset > size_ || n > size_ - offset)
    fail("%s: truncated at byte offset %llu: need %zu bytes for %s, %llu left", name_.c_str(),
         (unsigned long long)offset, n, what,
         (unsigned long long)(offset > size_ ? 0 : size_ - offset));
  out.resize(n);
  if (fd_ < 0) {
    if (n) std::memcpy(out.data(), buffer_.data() + offset, n);
    return;
  }
  size_t got = 0;
  while (got < n) {
    const ssize_t r = ::pread(fd_, out.data() + got, n - got, off_t(offset + got));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0)
      fail("%s: read error at byte offset %llu (%s): %s", name_.c_str(),
           (unsigned long long)(offset + got), what, std::strerror(errno));
    if (r == 0)
      fail(
          "%s: cut short while being read: nothing at byte offset %llu (%s); it had %llu bytes when opened",
          name_.c_str(), (unsigned long long)(offset + got), what, (unsigned long long)size_);
    got += size_t(r);
  }
}

}  // namespace hida::sensor
