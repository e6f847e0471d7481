// hidactl: talk to a running hidad over its control socket (over ssh on the wearable).
//   hidactl status | say "find a chair" | scans [--json] | export N DIR | set range 2 |
//   set verbosity brief
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/daemon/daemon.hpp"

namespace {

// `export N DIR`: the daemon lists scan N's files (it never writes where a client names); hidactl
// copies them into DIR, which it creates. Returns the exit code.
int export_scan(const std::string& socket, const std::string& id, const std::string& dir,
                double timeout) {
  namespace fs = std::filesystem;
  const std::string reply = hida::daemon::control_request(socket, "export " + id, timeout);
  if (reply.rfind("error", 0) == 0) {
    std::fputs(reply.c_str(), stderr);
    return 1;
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) hida::fail("%s: cannot create: %s", dir.c_str(), ec.message().c_str());
  std::istringstream files(reply);
  int copied = 0;
  for (std::string file; std::getline(files, file);) {
    if (file.empty()) continue;
    const fs::path to = fs::path(dir) / fs::path(file).filename();
    fs::copy_file(file, to, fs::copy_options::overwrite_existing, ec);
    if (ec) hida::fail("%s: cannot copy to %s: %s", file.c_str(), to.c_str(), ec.message().c_str());
    std::printf("%s\n", to.c_str());
    ++copied;
  }
  if (copied == 0) hida::fail("scan %s has no files", id.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Control a running hidad: status, say \"find a chair\", scans [--json], export N DIR, "
      "set range 2, set verbosity brief|normal|detailed, set units metres|feet|steps, set rate 200, "
      "help; watch follows its events"};
  std::string socket = hida::daemon::Settings{}.control_socket;
  double timeout = 30;
  std::vector<std::string> words;
  bool json = false;
  app.add_option("--socket", socket, "control socket of the daemon")->capture_default_str();
  app.add_option("--timeout", timeout, "seconds to wait for the answer")->capture_default_str();
  app.add_option("request", words, "the request, e.g. status")->required();
  app.add_flag("--json", json, "with scans: the saved scans as a JSON array (status is JSON)");
  // A usage error like any other (exit 2), thrown inside the parse.
  app.callback([&] {
    if (json && words != std::vector<std::string>{"scans"})
      throw CLI::ValidationError("--json", "only goes with scans");
  });
  HIDA_CLI_PARSE(app, argc, argv);
  std::string line;
  for (const auto& w : words) line += (line.empty() ? "" : " ") + w;
  if (json) line = "scans json";
  try {
    if (words.size() == 3 && words[0] == "export")
      return export_scan(socket, words[1], words[2], timeout);
    if (line == "watch") {  // one JSON line per event until the daemon stops or hidactl is killed
      hida::daemon::control_watch(socket, [](const std::string& l) {
        std::printf("%s\n", l.c_str());
        std::fflush(stdout);
        return !std::ferror(stdout);
      });
      return 0;
    }
    const std::string reply = hida::daemon::control_request(socket, line, timeout);
    std::fputs(reply.c_str(), stdout);
    return reply.rfind("error", 0) == 0 ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hidactl: %s\n", e.what());
    return 1;
  }
}
