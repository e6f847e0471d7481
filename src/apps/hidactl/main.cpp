// hidactl: talk to a running hidad over its control socket (over ssh on the wearable).
//   hidactl status | say "find a chair" | scans | export N DIR | set range 2 | set verbosity brief
#include <CLI/CLI.hpp>
#include <cstdio>

#include "hida/core/config.hpp"
#include "hida/core/error.hpp"
#include "hida/daemon/daemon.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Control a running hidad: status, say \"find a chair\", scans, export N DIR, "
               "set range 2, set verbosity brief|normal|detailed, help"};
  std::string socket = hida::Config{}.daemon.control_socket;
  double timeout = 30;
  std::vector<std::string> words;
  app.add_option("--socket", socket, "control socket of the daemon")->capture_default_str();
  app.add_option("--timeout", timeout, "seconds to wait for the answer")->capture_default_str();
  app.add_option("request", words, "the request, e.g. status")->required();
  CLI11_PARSE(app, argc, argv);
  std::string line;
  for (const auto& w : words) line += (line.empty() ? "" : " ") + w;
  try {
    const std::string reply = hida::daemon::control_request(socket, line, timeout);
    std::fputs(reply.c_str(), stdout);
    return reply.rfind("error", 0) == 0 ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hidactl: %s\n", e.what());
    return 1;
  }
}
