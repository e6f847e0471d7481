// Logging that journald understands: when the process runs under systemd (its stderr is the
// stream JOURNAL_STREAM names) each line is one journal entry with fields (journal_fields(): its
// priority, the program, the component and the scan it is about, so `journalctl HIDA_SCAN_ID=3`
// shows one scan's story), or, should the journal refuse it, a stderr line with a syslog
// priority prefix ("<6>..."); elsewhere "hida[level]: ..." with the local time. Quiet by
// default: only warnings and errors are printed until set_level() asks for more. Safe to call
// from any thread (one write per line).
#pragma once

#include <string>
#include <string_view>
#include <vector>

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

// The scan the lines written by this thread are about, while the scope lives: a number that
// hidad gives each scan it starts. A nested scope stands for the outer one until it ends; other
// threads are not affected. 0 is no scan.
class ScanScope {
 public:
  explicit ScanScope(int scan);
  ~ScanScope();
  ScanScope(const ScanScope&) = delete;
  ScanScope& operator=(const ScanScope&) = delete;

 private:
  int outer_;
};
// This thread's scan, or 0.
int current_scan();

// One line's journal entry as sd_journal_sendv takes it, "KEY=value" each: MESSAGE, PRIORITY,
// SYSLOG_IDENTIFIER (`program`), HIDA_COMPONENT (the message's lower-case "tracking: " prefix,
// when it has one) and HIDA_SCAN_ID (when `scan` is not 0).
std::vector<std::string> journal_fields(Level level, std::string_view message,
                                        std::string_view program, int scan);

}  // namespace hida::log
