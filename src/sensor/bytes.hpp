// Reading recordings: pread at any offset (never a memory map, which a file cut short turns into
// SIGBUS), and a bounds-checked little-endian cursor whose every failure names the file and the
// byte offset ("x.bag: truncated at byte offset 4123: need 8 bytes for chunk size").
#pragma once

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "hida/core/error.hpp"

namespace hida::sensor {

// Reads of a recording at any offset, by pread into the caller's buffer: a file cut short while
// it is read (a replayed recording truncated or replaced) is an error naming the file and the
// offset, where a mapping of it raises SIGBUS. Built on a buffer instead (tests, fuzzers), it
// reads from that.
class RandomAccessFile {
 public:
  explicit RandomAccessFile(const std::string& path);                  // throws hida::Error
  RandomAccessFile(std::span<const uint8_t> bytes, std::string name);  // `bytes` must outlive it
  ~RandomAccessFile();
  RandomAccessFile(const RandomAccessFile&) = delete;
  RandomAccessFile& operator=(const RandomAccessFile&) = delete;
  uint64_t size() const { return size_; }  // when opened
  const std::string& name() const { return name_; }
  // [offset, offset + n) into `out` (resized to n); throws hida::Error naming the file, the
  // offset and `what` when the file does not hold them, or no longer does.
  void read(uint64_t offset, size_t n, std::vector<uint8_t>& out, const char* what) const;

 private:
  int fd_ = -1;
  std::span<const uint8_t> buffer_;
  uint64_t size_ = 0;
  std::string name_;
};

class ByteCursor {
 public:
  // `base` is the offset of bytes[0] in the file, so nested buffers (a decompressed chunk)
  // report positions the reader can map back.
  ByteCursor(std::span<const uint8_t> bytes, const std::string& name, uint64_t base = 0)
      : bytes_(bytes), name_(&name), base_(base) {}

  size_t pos() const { return pos_; }
  uint64_t file_offset() const { return base_ + pos_; }
  size_t left() const { return bytes_.size() - pos_; }
  bool done() const { return pos_ == bytes_.size(); }
  void seek(size_t p) {
    if (p > bytes_.size()) fail_at("seek past the end");
    pos_ = p;
  }
  void need(size_t n, const char* what) const {
    if (n > left())
      fail("%s: truncated at byte offset %llu: need %zu bytes for %s, %zu left", name_->c_str(),
           (unsigned long long)file_offset(), n, what, left());
  }
  std::span<const uint8_t> take(size_t n, const char* what) {
    need(n, what);
    auto s = bytes_.subspan(pos_, n);
    pos_ += n;
    return s;
  }
  template <typename T>
  T get(const char* what) {
    T v;
    std::memcpy(&v, take(sizeof(T), what).data(), sizeof(T));
    return v;
  }
  uint8_t u8(const char* w) { return get<uint8_t>(w); }
  uint32_t u32(const char* w) { return get<uint32_t>(w); }
  int32_t i32(const char* w) { return get<int32_t>(w); }
  uint64_t u64(const char* w) { return get<uint64_t>(w); }
  float f32(const char* w) { return get<float>(w); }
  double f64(const char* w) { return get<double>(w); }
  // u32 length + bytes (ROS strings and arrays).
  std::string ros_string(const char* what) {
    const uint32_t n = u32(what);
    auto s = take(n, what);
    return std::string(s.begin(), s.end());
  }
  [[noreturn]] void fail_at(const std::string& why) const {
    fail("%s: %s at byte offset %llu", name_->c_str(), why.c_str(),
         (unsigned long long)file_offset());
  }

 private:
  std::span<const uint8_t> bytes_;
  const std::string* name_;
  uint64_t base_;
  size_t pos_ = 0;
};

}  // namespace hida::sensor
