// The `hida` tool's subcommand interface. A module adds a command by defining
//   extern const hida::cli::Command hida_command_<name> = {"<name>", "<one-line summary>", &run};
// (extern: a namespace-scope const has internal linkage otherwise, and the generated table
// could not link to it)
// in a source registered with hida_add_command() (cmake/HidaModule.cmake).
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

namespace CLI {
class App;
}

namespace hida::cli {

// HIDA's version, as the build's project() gives it.
const char* version();

// Parses a command line the way every HIDA tool does, or returns the exit code the process must
// end with: 0 after --help or --version ("hida 0.1.0"), 2 after a usage error (CLI11's message
// on stderr; POSIX tools use 2, CLI11's own codes are 100 and up). -1: parsed, go on. The usage
// line names the tool ("hida track", not "track"). Use through HIDA_CLI_PARSE.
int parse(CLI::App& app, int argc, char** argv);
#define HIDA_CLI_PARSE(app, argc, argv)                                                          \
  do {                                                                                           \
    if (const int hida_cli_exit = ::hida::cli::parse((app), (argc), (argv)); hida_cli_exit >= 0) \
      return hida_cli_exit;                                                                      \
  } while (0)

struct Command {
  const char* name;
  const char* summary;
  // argv[0] is the command name; returns the process exit code.
  int (*run)(int argc, char** argv);
};

// Runs a command and turns any escaping exception into "hida <name>: error: ..." on stderr and
// exit code 1, so no user ever sees an abort or a stack trace.
int run_guarded(const Command& command, int argc, char** argv);

// The last lines of every `hida bench <area>`, one per goal, in the form scripts grep for:
//   goal <name>: <value> <unit> (target <op> <target>) ok|short
// op is ">=" or "<=".
void print_goal(const char* name, double value, const char* unit, const char* op, double target);

// A progress line on stderr while a long command runs ("hida sim: 240/600 frames"), only when
// stderr is a terminal: a pipe, a file or the journal gets none of it. Redrawn in place at most
// five times a second and erased when the Progress ends, so the command's own output stays as it
// was. advance() may be called from any thread.
class Progress {
 public:
  Progress(std::string label, int64_t total, std::string unit);  // total <= 0: not known
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  void advance(int64_t n = 1);
  bool shown() const { return shown_; }  // stderr is a terminal

 private:
  const std::string label_, unit_;
  const int64_t total_;
  const bool shown_;
  std::atomic<int64_t> done_{0};
  std::atomic<int64_t> next_draw_ns_{0};  // steady clock; the first advance() draws
};

// This process's memory in MB: resident now and the peak so far (for `hidactl status`, the soak
// and the benches).
struct ProcessMemory {
  double resident_mb = 0;
  double peak_mb = 0;
};
ProcessMemory process_memory();

}  // namespace hida::cli
