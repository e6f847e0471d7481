// Logging that journald understands: each line goes to stderr with a syslog priority prefix
// ("<6>...") when the process runs under systemd (JOURNAL_STREAM is set), or as
// "hida[level]: ..." on a terminal. Quiet by default: only warnings and errors are printed
// until set_level() asks for more. Safe to call from any thread (one write per line).
#pragma once

#include <string_view>

namespace hida::log {

// Syslog priorities, the numbers journald stores.
enum class Level : int { error = 3, warning = 4, notice = 5, info = 6, debug = 7 };

void set_level(Level level);
Level level();
bool enabled(Level level);
// Parses "error" | "warning" | "notice" | "info" | "debug"; throws hida::Error otherwise.
Level parse_level(std::string_view name);

// printf-style, checked by the compiler; a line below the level in force is not formatted.
void write(Level level, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
void error(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void warn(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void notice(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void info(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void debug(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

}  // namespace hida::log
