// hidad: the HIDA daemon. systemd starts it at boot (systemd/hida.service); for a replayed wear
// cycle without camera, microphone or headset:
//   hidad --replay <recording> --audio-in <script.wav> --audio-out <dir> --exit-when-done
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/daemon/daemon.hpp"

namespace {
hida::daemon::DaemonSignals g_signals;
extern "C" void on_signal(int sig) {
  if (sig == SIGHUP) g_signals.reload = true;
  else g_signals.terminate = true;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"HIDA daemon: scans a room with a depth camera and answers by voice"};
  hida::daemon::DaemonOptions o;
  app.add_option("--config", o.config_path,
                 "configuration file (config/hida.yaml); default: built-in defaults");
  app.add_option(
      "--replay", o.replay,
      "scan from this recording (TUM/simulator folder, .bag, .sens) instead of the camera");
  app.add_option("--audio-in", o.audio_in, "listen to this WAV/raw file instead of the microphone");
  app.add_option("--audio-out", o.audio_out,
                 "write speech.wav and transcript.txt here instead of playing them");
  app.add_option("--state-dir", o.state_dir, "where scans are saved (overrides daemon.state_dir)");
  app.add_option("--socket", o.control_socket,
                 "control socket for hidactl (overrides daemon.control_socket)");
  app.add_flag("--exit-when-done", o.exit_when_done,
               "exit once the audio file has ended and all is quiet");
  bool fast = false;
  app.add_flag("--replay-fast", fast,
               "replay frames as fast as they are tracked, not in real time (soak tests)");
  HIDA_CLI_PARSE(app, argc, argv);
  o.replay_realtime = !fast;

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGTERM, SIGINT, SIGHUP}) sigaction(sig, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  try {
    return hida::daemon::run_daemon(o, g_signals);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hidad: error: %s\n", e.what());
    return 1;
  }
}
