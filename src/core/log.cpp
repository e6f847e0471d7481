#include "hida/core/log.hpp"

// The entry's code location would be this file's, the same for every line: left out.
#define SD_JOURNAL_SUPPRESS_LOCATION
#include <systemd/sd-journal.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <ctime>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "hida/core/error.hpp"

namespace hida::log {

namespace {
std::atomic<int> g_level{int(Level::warning)};
thread_local int t_scan = 0;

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

// journald sets JOURNAL_STREAM to "DEVICE:INODE" of the stream it reads a service's stderr from:
// then lines go to the journal itself, which stamps them. The variable passes on to children
// whose stderr is elsewhere (a shell started from the service), so stderr must be that stream
// (systemd.exec(5)); this also means journald runs, which matters because sd_journal_sendv
// reports success when there is no journal to send to.
bool under_journald() {
  static const bool yes = [] {
    const char* stream = std::getenv("JOURNAL_STREAM");
    unsigned long long device = 0, inode = 0;
    struct stat st {};
    return stream && std::sscanf(stream, "%llu:%llu", &device, &inode) == 2 &&
           ::fstat(STDERR_FILENO, &st) == 0 && st.st_dev == device && st.st_ino == inode;
  }();
  return yes;
}

// "tracking" of "tracking: lost": every line of HIDA's starts with its part's name.
std::string_view component(std::string_view message) {
  const size_t colon = message.find(": ");
  if (colon == 0 || colon > 16) return {};
  const std::string_view name = message.substr(0, colon);
  const bool word = std::all_of(name.begin(), name.end(),
                                [](char c) { return (c >= 'a' && c <= 'z') || c == ' '; });
  return word ? name : std::string_view();
}

// One entry, or false if the journal refused it (the caller falls back to stderr).
bool send_to_journal(Level l, const char* message) {
  const std::vector<std::string> fields =
      journal_fields(l, message, program_invocation_short_name, t_scan);
  std::vector<iovec> iov;
  iov.reserve(fields.size());
  for (const std::string& f : fields) iov.push_back({const_cast<char*>(f.data()), f.size()});
  return sd_journal_sendv(iov.data(), int(iov.size())) >= 0;
}
}  // namespace

ScanScope::ScanScope(int scan) : outer_(std::exchange(t_scan, scan)) {}
ScanScope::~ScanScope() { t_scan = outer_; }
int current_scan() { return t_scan; }

std::vector<std::string> journal_fields(Level l, std::string_view message, std::string_view program,
                                        int scan) {
  std::vector<std::string> fields = {"MESSAGE=" + std::string(message),
                                     strprintf("PRIORITY=%d", int(l)),
                                     "SYSLOG_IDENTIFIER=" + std::string(program)};
  if (const std::string_view c = component(message); !c.empty())
    fields.push_back("HIDA_COMPONENT=" + std::string(c));
  if (scan != 0) fields.push_back(strprintf("HIDA_SCAN_ID=%d", scan));
  return fields;
}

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
  // One call per line: sd_journal_sendv writes one datagram, and stdio locks the stream, so
  // lines from threads never interleave. journald stamps its entries itself; a terminal or a
  // file gets the local time to the millisecond.
  std::string line;
  if (under_journald()) {
    if (send_to_journal(l, body)) return;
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
