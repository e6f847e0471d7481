// What hidad answers on its control socket (docs/ARCHITECTURE.md, "Control socket"): one request
// line, one reply. `status`, `scans` (`scans json`) and `export N` are answered from the daemon's
// state; every other line is a dialogue command, entering where spoken ones do.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "hida/voice/voice.hpp"
#include "scan.hpp"
#include "scan_archive.hpp"

namespace hida::daemon {

// What `status` reports, gathered by the daemon from its threads' snapshots.
struct StatusView {
  voice::State state = voice::State::idle;
  bool perception_busy = false;
  TrackingSnapshot tracking;
  std::string model;  // architecture, or why objects cannot be recognised
  std::shared_ptr<const Scene> scene;
  int saved_scan = 0;
};
// One line of JSON.
std::string status_text(const StatusView& view);

struct ControlHandlers {
  std::function<StatusView()> status;
  const ScanArchive* archive = nullptr;
  // Runs a dialogue command and returns what it made the daemon say, or an "error: ..." line.
  std::function<std::string(const voice::UserCommand&)> command;
};
// The reply to one request line, newline-terminated.
std::string control_reply(const std::string& line, const ControlHandlers& handlers);

}  // namespace hida::daemon
