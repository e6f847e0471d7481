#include "hida/core/cli.hpp"
static int run(int, char**) { return 0; }
const hida::cli::Command hida_bench_engine = {"engine", "sparse-conv engine speed", &run};
