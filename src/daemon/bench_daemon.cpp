// hida bench daemon: the wearer's wait, end to end. Runs hidad on the bundled wear cycle (the
// seed-7 doorway spin and the spoken script of scripts/demo.sh, replayed in real time, so the
// tracking, audio and perception threads compete for the cores as they do on the wearable) and
// reads the daemon's own timing lines from its log: scan end -> first word, scan end -> result
// spoken, and the stage times of the close and of perception.
//
// No baseline runs beside it: the research system (ROS, RTAB-Map, a GPU) is not here. Its 8.8 s
// from scan end to the result (the HIDA research paper's runtime table, with a GPU) is quoted for the
// ratio.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include "hida/core/cli.hpp"
#include "hida/daemon/daemon.hpp"
#include "hida/voice/voice.hpp"
#include "hida/core/error.hpp"
#include "hida/sim/sim.hpp"

namespace fs = std::filesystem;
using namespace hida;

namespace {

constexpr double kPaperSeconds = 8.8;

// Runs a shell command; its output (stdout and stderr) and whether it exited 0.
std::pair<std::string, bool> shell(const std::string& cmd) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen((cmd + " 2>&1").c_str(), "r"), pclose);
  if (!pipe) return {"cannot start a shell", false};
  std::string text;
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof buf, pipe.get())) text.append(buf, n);
  return {text, pclose(pipe.release()) == 0};
}

// hidad beside this hida: the build tree keeps it in apps/hidad/, an install in the same bin/.
std::string find_hidad() {
  const fs::path self = fs::read_symlink("/proc/self/exe").parent_path();
  for (const fs::path& p : {self / "hidad" / "hidad", self / "hidad"})
    if (fs::is_regular_file(p)) return p.string();
  return "hidad";
}

double number_after(const std::string& log, const std::string& label) {
  std::smatch m;
  if (std::regex_search(log, m, std::regex(label + " ([0-9.]+)"))) return std::stod(m[1]);
  return -1;
}

double median(std::vector<double> v) {
  if (v.empty()) return -1;
  std::sort(v.begin(), v.end());
  return (v[(v.size() - 1) / 2] + v[v.size() / 2]) / 2;
}

int run(int argc, char** argv) {
  CLI::App app{"The wearer's wait end to end: hidad on the bundled replayed wear cycle"};
  int cycles = 3;
  std::string hidad = find_hidad();
  app.add_option("--cycles", cycles, "wear cycles (about 50 s each, in real time)")
      ->check(CLI::Range(1, 20));
  app.add_option("--hidad", hidad, "the daemon to run");
  int keep_raw = daemon::Settings{}.keep_raw_scans;
  app.add_option("--keep-raw-scans", keep_raw,
                 "daemon.keep_raw_scans (0: no raw recording, the baseline of its cost)")
      ->capture_default_str()
      ->check(CLI::Range(0, 10));
  HIDA_CLI_PARSE(app, argc, argv);

  const fs::path tmp = fs::temp_directory_path() / strprintf("hida-bench-daemon-%d", int(getpid()));
  fs::create_directories(tmp);
  std::printf("hida bench daemon (%s, %u cores)\n", hidad.c_str(),
              std::thread::hardware_concurrency());
  sim::SimOptions sim;
  sim.seed = 7;
  sim::simulate_to_folder(sim, (tmp / "recording").string());
  const std::string src = HIDA_SOURCE_DIR;
  auto [out, ok] =
      shell(strprintf("bash '%s/scripts/make_spoken_script.sh' '%s' '%s'", src.c_str(),
                      (tmp / "script.wav").c_str(), voice::Settings{}.wake_phrase.c_str()));
  if (!ok) throw Error("could not make the spoken script: " + out);
  std::ofstream(tmp / "hida.yaml")
      << "perception:\n  model: " << src << "/models/hida-ddunet-s.safetensors\n"
      << "daemon:\n  log_level: info\n  keep_raw_scans: " << keep_raw << "\n";

  std::vector<double> first_word, result, beacon_hz;
  std::printf("daemon.keep_raw_scans %d\n", keep_raw);
  std::printf("%-6s %12s %12s %10s %10s %14s  %s\n", "cycle", "first word s", "result s",
              "close ms", "beacon Hz", "raw kept/ms", "perception");
  for (int c = 1; c <= cycles; ++c) {
    const fs::path run = tmp / strprintf("cycle%d", c);
    fs::create_directories(run);
    const std::string cmd = strprintf(
        "'%s' --config '%s' --replay '%s' --audio-in '%s' --audio-out '%s' --state-dir '%s' --socket '%s' "
        "--exit-when-done",
        hidad.c_str(), (tmp / "hida.yaml").c_str(), (tmp / "recording").c_str(),
        (tmp / "script.wav").c_str(), (run / "speech").c_str(), (run / "state").c_str(),
        (run / "control.sock").c_str());
    const auto [log, exited] = shell(cmd);
    std::ofstream(run / "hidad.log") << log;
    const double w = number_after(log, "scan end to first word"),
                 r = number_after(log, "scan end to result spoken");
    // The beacon after "find a chair", until "obstacles" replaces it: how often its pan was
    // recomputed from the tracker's pose (the wearer stands still once the recording has ended).
    const double hz =
        number_after(log, "beacon: toward the [a-z ]+ ended \\([a-z ]+\\): [0-9]+ updates,");
    std::smatch stages;
    const bool has_stages = std::regex_search(log, stages, std::regex("perception: (PRE[^;\n]*)"));
    // The raw stream: frames kept of those tracked, and the wait for its writer at scan end.
    const double raw_frames = number_after(log, "scan: raw recording of"),
                 raw_ms = number_after(log, "scan: raw recording of [^;]+; finished in");
    std::printf("%-6d %12.2f %12.2f %10.0f %10.1f %7.0f/%-6.0f  %s%s\n", c, w, r,
                number_after(log, "ms to close: loop [0-9]+, map"), hz, raw_frames, raw_ms,
                has_stages ? stages[1].str().c_str() : "-",
                exited ? "" : "  (hidad failed: see its log)");
    std::fflush(stdout);
    if (!exited || w < 0 || r < 0) {
      std::printf("cycle %d did not complete; log: %s\n", c, (run / "hidad.log").c_str());
      continue;
    }
    first_word.push_back(w), result.push_back(r);
    if (hz >= 0) beacon_hz.push_back(hz);
  }
  const double mw = median(first_word), mr = median(result);
  std::printf(
      "\nmedian of %zu cycles: first word %.2f s, result %.2f s; the paper's result %.1f s (quoted, "
      "GPU): %.1fx\n",
      result.size(), mw, mr, kPaperSeconds, mr > 0 ? kPaperSeconds / mr : 0.0);
  std::error_code ec;
  fs::remove_all(tmp, ec);
  auto goal = [](const char* name, double v, double target) {
    std::printf("goal %s: %.2f s (target <= %.1f) %s\n", name, v, target,
                v >= 0 && v <= target ? "ok" : "short");
  };
  goal("scan_end_to_first_word", mw, 1.0);
  goal("scan_end_to_result", mr, 1.0);
  const double hz = median(beacon_hz);
  std::printf("goal beacon_update_rate: %.1f Hz (target >= 10) %s\n", hz,
              hz >= 10 ? "ok" : "short");
  return result.empty() ? 1 : 0;
}

}  // namespace

extern const hida::cli::Command hida_bench_daemon;
const hida::cli::Command hida_bench_daemon = {
    "daemon", "the wearer's wait end to end (hidad, replayed)", &run};
