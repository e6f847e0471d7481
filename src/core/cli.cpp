#include "hida/core/cli.hpp"

#include <CLI/CLI.hpp>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>

#include "hida/core/error.hpp"

namespace hida::cli {

const char* version() { return HIDA_VERSION; }

int parse(CLI::App& app, int argc, char** argv) {
  // A tool's name is its program's ("hidad"); a subcommand's is argv[0] ("track").
  std::string name = app.get_name();
  if (name.empty() && argc > 0) {
    name = argv[0];
    name = name.substr(name.rfind('/') + 1);
  }
  app.name(name.rfind("hida", 0) == 0 ? name : "hida " + name);
  app.set_version_flag("--version", std::string("hida ") + version());
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // app.exit prints the help, the version or the error; it returns 0 for --help / --version.
    return app.exit(e) == 0 ? 0 : 2;
  }
  return -1;
}

int run_guarded(const Command& command, int argc, char** argv) {
  try {
    return command.run(argc, argv);
  } catch (const Error& e) {
    std::fprintf(stderr, "hida %s: error: %s\n", command.name, e.what());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "hida %s: error: out of memory\n", command.name);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hida %s: error: %s\n", command.name, e.what());
  }
  return 1;
}

void print_goal(const char* name, double value, const char* unit, const char* op, double target) {
  const bool ok = std::strcmp(op, ">=") == 0 ? value >= target : value <= target;
  std::printf("goal %s: %.4g %s (target %s %g) %s\n", name, value, unit, op, target,
              ok ? "ok" : "short");
}

ProcessMemory process_memory() {
  ProcessMemory m;
  long pages_total = 0, pages_resident = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages_total, &pages_resident) == 2)
      m.resident_mb = double(pages_resident) * double(::sysconf(_SC_PAGESIZE)) / (1 << 20);
    std::fclose(f);
  }
  rusage ru{};
  if (getrusage(RUSAGE_SELF, &ru) == 0)
    m.peak_mb = double(ru.ru_maxrss) / 1024;  // ru_maxrss is in KiB
  return m;
}

Progress::Progress(std::string label, int64_t total, std::string unit)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), shown_(isatty(2) == 1) {}

Progress::~Progress() {
  if (shown_ && done_ > 0) std::fputs("\r\033[K", stderr);  // erase the line
}

void Progress::advance(int64_t n) {
  const int64_t done = done_ += n;
  if (!shown_) return;
  const int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::steady_clock::now().time_since_epoch())
                          .count();
  int64_t due = next_draw_ns_.load();
  // One thread draws per 200 ms: the one that moves the deadline on.
  if (now < due || !next_draw_ns_.compare_exchange_strong(due, now + 200'000'000)) return;
  if (total_ > 0)
    std::fprintf(stderr, "\r\033[K%s: %lld/%lld %s (%.0f %%)", label_.c_str(), (long long)done,
                 (long long)total_, unit_.c_str(), 100.0 * double(done) / double(total_));
  else std::fprintf(stderr, "\r\033[K%s: %lld %s", label_.c_str(), (long long)done, unit_.c_str());
  std::fflush(stderr);
}

}  // namespace hida::cli
