// hida: the offline tool. `hida <command> [options]`; `hida <command> --help` for each.
#include <cstdio>
#include <cstring>
#include <exception>

#include "hida/core/cli.hpp"
#include "hida_commands.inc"

namespace {

void print_usage(FILE* out) {
  std::fprintf(out, "usage: hida <command> [options]\n\ncommands:\n");
  for (const auto* const* c = kCommands; *c; ++c)
    std::fprintf(out, "  %-10s %s\n", (*c)->name, (*c)->summary);
  std::fprintf(out, "\n`hida <command> --help` describes each.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    print_usage(stderr);
    return 2;
  }
  if (!std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") ||
      !std::strcmp(argv[1], "help")) {
    print_usage(stdout);
    return 0;
  }
  if (!std::strcmp(argv[1], "--version")) {
    std::printf("hida %s\n", hida::cli::version());
    return 0;
  }
  for (const auto* const* c = kCommands; *c; ++c) {
    if (std::strcmp((*c)->name, argv[1]) != 0) continue;
    return hida::cli::run_guarded(**c, argc - 1, argv + 1);
  }
  std::fprintf(stderr, "hida: unknown command '%s'\n\n", argv[1]);
  print_usage(stderr);
  return 2;
}
