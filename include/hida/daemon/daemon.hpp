// hidad's building blocks: the store of saved scans, the control socket `hidactl` talks to,
// systemd notification, and the Daemon that wires sensor, tracking, perception, guidance and
// voice threads together.
#pragma once

#include <atomic>
#include <deque>
#include <mutex>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hida/core/heartbeat.hpp"
#include "hida/core/settings.hpp"

namespace hida::daemon {

// The daemon section of config/hida.yaml.
struct Settings {
  std::string state_dir = "/var/lib/hida";  // saved scans go to <state_dir>/scans
  std::string control_socket = "/run/hida/control.sock";
  int max_saved_scans = 20;      // oldest removed beyond this count ...
  int max_saved_scans_mb = 500;  // ... or this size
  // The newest N saved scans keep their raw stream (raw/, a TUM folder that `hida replay` and
  // `hidad --replay` read), counted in the bounds above: about 100 MB for a 20 s scan at 640x480.
  int keep_raw_scans = 1;
  std::string log_level = "notice";  // one line per event: the story of each scan in the journal
};
settings::Section settings_section(Settings& s);

// ---------------------------------------------------------------------------------------------
// Saved scans: <root>/<id>/ with the labelled cloud, top view, JSON summary and trajectory.
// A scan is written into a hidden temp folder and renamed into place, so a power cut or a full
// disk never leaves a half-written scan, and never touches one already saved. Oldest scans are
// deleted beyond the count and size bounds after a new one is safely in place; scans already over
// the bounds go before the write. A full disk (StorageFull from the writer) deletes the oldest
// scans one at a time until the new one fits.

struct SavedScan {
  int id = 0;
  std::string dir;
  uint64_t bytes = 0;
  int removed_for_space = 0;  // old scans deleted because the disk was full
};

class ScanStore {
 public:
  ScanStore(std::string root, int max_count, uint64_t max_bytes);
  // `write(dir)` fills the temp folder; throws hida::Error (and saves nothing) if it or the
  // rename fails, hida::StorageFull if the disk is full with no old scan left to delete.
  SavedScan save(const std::function<void(const std::string& dir)>& write);
  std::vector<SavedScan> list() const;  // oldest first
  std::optional<SavedScan> find(int id) const;
  const std::string& root() const { return root_; }

 private:
  void prune();
  int next_id();
  void write_scan(int id, const std::function<void(const std::string& dir)>& write);
  std::string root_;
  int max_count_;
  uint64_t max_bytes_;
};

// ---------------------------------------------------------------------------------------------
// The control socket: a Unix stream socket, one request line per connection, one reply text.
// Only the service user and its group may connect (mode 0660). Lines longer than 4 KiB, or
// not valid text, get an error reply. Clients are served concurrently: each has 2 s from
// connecting to send its whole line (a trickling or silent client is dropped then and delays
// no other), and at most 64 are open at once. The path must be free or a stale socket: a
// regular file there, or a socket another hidad answers on, is refused.
//
// The request "watch" keeps its connection open: the server answers "ok: watching" and then sends
// every line given to publish() until the client hangs up. A watcher that does not read what it
// is sent (its socket buffer full) is dropped; published lines wait in a queue of at most 256,
// the oldest dropped beyond that, so a flood never grows memory or delays requests.

class ControlServer {
 public:
  using Handler = std::function<std::string(const std::string& line)>;
  ControlServer(std::string path, Handler handler);
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;
  const std::string& path() const { return path_; }
  // Seconds since the serving thread last came round its loop (at least every 0.5 s when well).
  double stalled_s() const { return beat_.age_s(); }
  // Sends `line` (one line of text, no newline) to every watcher. Never blocks; any thread.
  void publish(const std::string& line);

 private:
  struct Client;
  void serve();
  bool accept_clients(std::vector<Client>& clients);
  void read_client(Client& c);
  std::string reply_to(std::string line);
  void send_published(std::vector<Client>& clients);
  std::string path_;
  Handler handler_;
  Heartbeat beat_;
  int listen_fd_ = -1;
  int wake_fd_[2] = {-1, -1};     // written once: stop
  int publish_fd_[2] = {-1, -1};  // a byte per publish(): lines are waiting
  std::mutex published_mutex_;
  std::deque<std::string> published_;  // guarded by published_mutex_, at most kMaxPublished
  std::thread thread_;
};

// Follows a hidad's published events (the "watch" request): calls `line` for each until the
// daemon closes the connection or `line` returns false. Throws hida::Error if it is not there.
void control_watch(const std::string& socket_path,
                   const std::function<bool(const std::string&)>& line);

// Refuses (hida::Error) a socket path that is not free: a regular file or anything else that is
// not a socket, or a socket another process answers on. True when a stale socket is there.
bool check_socket_path(const std::string& path);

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
