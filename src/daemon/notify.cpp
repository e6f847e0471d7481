#include <cstdlib>
#include <systemd/sd-daemon.h>

#include "hida/daemon/daemon.hpp"

namespace hida::daemon {

void notify_ready() { sd_notify(0, "READY=1"); }
void notify_watchdog() { sd_notify(0, "WATCHDOG=1"); }
void notify_stopping() { sd_notify(0, "STOPPING=1"); }
void notify_status(const std::string& status) { sd_notify(0, ("STATUS=" + status).c_str()); }

double watchdog_interval_s() {
  uint64_t usec = 0;
  return sd_watchdog_enabled(0, &usec) > 0 ? double(usec) * 1e-6 : 0.0;
}

}  // namespace hida::daemon
