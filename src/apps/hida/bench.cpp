// `hida bench <area>`: the benchmarks the modules register with hida_add_bench(). Each prints
// ratios against a baseline measured in the same run and ends with `goal ...` lines.
#include <cstdio>
#include <cstring>
#include <string>

#include "hida/core/cli.hpp"

#include "hida_benches.inc"

namespace {

void usage(FILE* out) {
  std::fprintf(out, "usage: hida bench <area> [options]\n\nareas:\n");
  for (const auto* const* b = kBenches; *b; ++b)
    std::fprintf(out, "  %-10s %s\n", (*b)->name, (*b)->summary);
}

int run(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  for (const auto* const* b = kBenches; *b; ++b)
    if (!std::strcmp((*b)->name, argv[1])) {
      // The area's argv[0] names it in its usage line: "Usage: hida bench track".
      std::string name = std::string("bench ") + argv[1];
      argv[1] = name.data();
      return hida::cli::run_guarded(**b, argc - 1, argv + 1);
    }
  std::fprintf(stderr, "hida bench: unknown area '%s'\n", argv[1]);
  usage(stderr);
  return 2;
}

}  // namespace

extern const hida::cli::Command hida_command_bench = {
    "bench", "measure speed and accuracy goals of an area", &run};
