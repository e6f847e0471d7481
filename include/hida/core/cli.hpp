// The `hida` tool's subcommand interface. A module adds a command by defining
//   extern const hida::cli::Command hida_command_<name> = {"<name>", "<one-line summary>", &run};
// (extern: a namespace-scope const has internal linkage otherwise, and the generated table
// could not link to it)
// in a source registered with hida_add_command() (cmake/HidaModule.cmake).
#pragma once

namespace hida::cli {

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

// This process's memory in MB: resident now and the peak so far (for `hidactl status`, the soak
// and the benches).
struct ProcessMemory {
  double resident_mb = 0;
  double peak_mb = 0;
};
ProcessMemory process_memory();

}  // namespace hida::cli
