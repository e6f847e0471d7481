// hidad's building blocks: the store of saved scans, the control socket `hidactl` talks to,
// systemd notification, and the Daemon that wires sensor, tracking, perception, guidance and
// voice threads together.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace hida::daemon {

// ---------------------------------------------------------------------------------------------
// Saved scans: <root>/<id>/ with the labelled cloud, top view, JSON summary and trajectory.
// A scan is written into a hidden temp folder and renamed into place, so a power cut or a full
// disk never leaves a half-written scan, and never touches one already saved. Oldest scans are
// deleted beyond the count and size bounds, only after a new one is safely in place.

struct SavedScan {
  int id = 0;
  std::string dir;
  uint64_t bytes = 0;
};

class ScanStore {
 public:
  ScanStore(std::string root, int max_count, uint64_t max_bytes);
  // `write(dir)` fills the temp folder; throws hida::Error (and saves nothing) if it or the
  // rename fails.
  SavedScan save(const std::function<void(const std::string& dir)>& write);
  std::vector<SavedScan> list() const;  // oldest first
  std::optional<SavedScan> find(int id) const;
  const std::string& root() const { return root_; }

 private:
  void prune();
  std::string root_;
  int max_count_;
  uint64_t max_bytes_;
};

// ---------------------------------------------------------------------------------------------
// The control socket: a Unix stream socket, one request line per connection, one reply text.
// Only the service user and its group may connect (mode 0660). Lines longer than 4 KiB, or
// not valid text, get an error reply; a client that stalls is dropped after 2 s.

class ControlServer {
 public:
  using Handler = std::function<std::string(const std::string& line)>;
  ControlServer(std::string path, Handler handler);
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;
  const std::string& path() const { return path_; }

 private:
  void serve();
  std::string path_;
  Handler handler_;
  int listen_fd_ = -1;
  int wake_fd_[2] = {-1, -1};
  std::thread thread_;
};

// Sends one request and returns the reply; throws hida::Error if the daemon is not there.
std::string control_request(const std::string& socket_path, const std::string& line,
                            double timeout_s = 5.0);

// ---------------------------------------------------------------------------------------------
// systemd: READY=1 / WATCHDOG=1 / STATUS= / STOPPING=1 (no-ops without NOTIFY_SOCKET).

void notify_ready();
void notify_watchdog();
void notify_status(const std::string& status);
void notify_stopping();
// The watchdog period systemd asked for (WATCHDOG_USEC), or 0 when there is none.
double watchdog_interval_s();

// ---------------------------------------------------------------------------------------------
// The daemon itself: the threads of ARCHITECTURE.md around the dialogue state machine.

struct DaemonOptions {
  std::string config_path;      // "" = built-in defaults
  std::string replay;           // a recording to scan from instead of sensor.source
  std::string audio_in;         // a WAV/raw file to listen to instead of the microphone
  std::string audio_out;        // a folder for speech.wav + transcript.txt instead of the headset
  std::string state_dir;        // overrides daemon.state_dir
  std::string control_socket;   // overrides daemon.control_socket
  bool exit_when_done = false;  // replay: exit once the audio has ended and all is quiet
  bool replay_realtime = true;  // false: replay frames as fast as tracking takes them (soak)
};

// Set from signal handlers; the daemon polls them at every tick (<= 100 ms).
struct DaemonSignals {
  std::atomic<bool> terminate{false};
  std::atomic<bool> reload{false};
};

// Runs until `signals.terminate` (or, with exit_when_done, the end of the replay). Returns the
// process exit code. Throws hida::Error only for what makes starting impossible (bad config,
// socket path taken by another daemon).
int run_daemon(const DaemonOptions& options, DaemonSignals& signals);

}  // namespace hida::daemon
