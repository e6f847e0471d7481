#include "hida/core/cli.hpp"

#include <CLI/CLI.hpp>
#include <sys/resource.h>
#include <unistd.h>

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

}  // namespace hida::cli
