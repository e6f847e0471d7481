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

}  // namespace hida::cli
