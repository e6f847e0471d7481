#include "hida/core/log.hpp"

#include <atomic>
#include <chrono>
#include <ctime>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "hida/core/error.hpp"

namespace hida::log {

namespace {
std::atomic<int> g_level{int(Level::warning)};

const char* level_name(Level l) {
  switch (l) {
    case Level::error: return "error";
    case Level::warning: return "warning";
    case Level::notice: return "notice";
    case Level::info: return "info";
    case Level::debug: return "debug";
  }
  return "?";
}

// journald sets JOURNAL_STREAM for services whose stderr it reads; then "<N>" prefixes carry
// the priority and journald adds its own timestamp.
bool under_journald() {
  static const bool yes = std::getenv("JOURNAL_STREAM") != nullptr;
  return yes;
}
}  // namespace

void set_level(Level level) { g_level.store(int(level), std::memory_order_relaxed); }
Level level() { return Level(g_level.load(std::memory_order_relaxed)); }
bool enabled(Level l) { return int(l) <= g_level.load(std::memory_order_relaxed); }

Level parse_level(std::string_view name) {
  for (Level l : {Level::error, Level::warning, Level::notice, Level::info, Level::debug})
    if (name == level_name(l)) return l;
  fail("unknown log level '%.*s' (expected error, warning, notice, info or debug)",
       int(name.size()), name.data());
}

static void write_line(Level l, const char* fmt, va_list args) {
  char body[2048];
  std::vsnprintf(body, sizeof body, fmt, args);
  // One fputs per line: stdio locks the stream, so lines from threads never interleave. journald
  // stamps its entries itself; a terminal or a file gets the local time to the millisecond.
  std::string line;
  if (under_journald()) {
    line = strprintf("<%d>%s\n", int(l), body);
  } else {
    const auto now = std::chrono::system_clock::now();
    const std::time_t t = std::chrono::system_clock::to_time_t(now);
    const int ms =
        int(std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() %
            1000);
    std::tm local{};
    localtime_r(&t, &local);
    char stamp[32];
    std::strftime(stamp, sizeof stamp, "%F %T", &local);
    line = strprintf("%s.%03d hida[%s]: %s\n", stamp, ms, level_name(l), body);
  }
  std::fputs(line.c_str(), stderr);
}

void write(Level l, const char* fmt, ...) {
  va_list args;
  va_start(args, fmt);
  write_line(l, fmt, args);
  va_end(args);
}

#define HIDA_LOG_FN(name, lvl)         \
  void name(const char* fmt, ...) {    \
    if (!enabled(Level::lvl)) return;  \
    va_list args;                      \
    va_start(args, fmt);               \
    write_line(Level::lvl, fmt, args); \
    va_end(args);                      \
  }
HIDA_LOG_FN(error, error)
HIDA_LOG_FN(warn, warning)
HIDA_LOG_FN(notice, notice)
HIDA_LOG_FN(info, info)
HIDA_LOG_FN(debug, debug)
#undef HIDA_LOG_FN

}  // namespace hida::log
