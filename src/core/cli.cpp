#include "hida/core/cli.hpp"

#include <cstdio>
#include <exception>
#include <new>

#include "hida/core/error.hpp"

namespace hida::cli {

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

}  // namespace hida::cli
