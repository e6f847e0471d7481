// Small file helpers: whole-file reads with clear errors, and atomic writes (a temp file in the
// same directory, fsync, rename) so a power cut never leaves a half-written file behind.
#pragma once

#include <cstdio>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "hida/core/error.hpp"

namespace hida {

// A write that failed because the filesystem is full (ENOSPC, EDQUOT): callers that can make
// room (the scan store) catch it apart from other errors.
struct StorageFull : Error {
  using Error::Error;
};

// The one bounded read every parser uses: the file must be a regular file of at most
// `max_bytes` (a symlink to /dev/zero or a FIFO is refused, not read until memory runs out), and
// is read with exactly the size it had when opened. Errors name the file.
constexpr uint64_t kMaxReadBytes = uint64_t(2) << 30;
std::string read_text_file(const std::string& path, uint64_t max_bytes = kMaxReadBytes);
// The open behind it, for readers that read a file in parts: a read-only descriptor of a regular
// file and its size; throws hida::Error naming the file otherwise.
int open_regular_file(const std::string& path, uint64_t& size);
std::vector<uint8_t> read_binary_file(const std::string& path, uint64_t max_bytes = kMaxReadBytes);

// A data file named in the config (the model): a relative path is looked for in the working
// directory (a source checkout), then in the install's data directory (/usr/share/hida).
std::string resolve_data_path(const std::string& path);

// Calls `write` with a FILE* opened on a temp file next to `path`, then fsyncs and renames it
// over `path`. On any failure (including a full disk) the temp file is removed, `path` is left
// as it was, and hida::Error is thrown. Sync::later leaves out the fsync, for the many files of
// a recording that one sync_file_system() makes durable before the list naming them is written.
enum class Sync { now, later };
void write_file_atomically(const std::string& path, const std::function<void(std::FILE*)>& write,
                           Sync sync = Sync::now);
// Everything written to the file system that holds `dir` reaches the disk (syncfs); throws
// hida::Error naming `dir` when it cannot (a full disk shows here, as at fsync).
void sync_file_system(const std::string& dir);
void write_text_file_atomically(const std::string& path, const std::string& text);

}  // namespace hida
