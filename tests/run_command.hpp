// Runs a shell command for a test and returns its exit code and its stdout + stderr.
#pragma once

#include <cstdio>
#include <string>
#include <sys/wait.h>

struct CommandResult {
  int code = -1;       // exit status, -1 if killed by a signal
  std::string output;  // stdout and stderr, interleaved
};

inline CommandResult run_command(const std::string& command) {
  CommandResult r;
  std::FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) r.output += buf;
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}
