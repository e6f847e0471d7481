#include "hida/daemon/daemon.hpp"

namespace hida::daemon {

settings::Section settings_section(Settings& s) {
  using namespace settings;
  return {"daemon",
          {{"state_dir", s.state_dir, NonEmptyPath{}},
           {"control_socket", s.control_socket, NonEmptyPath{}},
           {"max_saved_scans", s.max_saved_scans, IntRange{0, 10000}},
           {"max_saved_scans_mb", s.max_saved_scans_mb, IntRange{1, 1000000}},
           {"keep_raw_scans", s.keep_raw_scans, IntRange{0, 10000}},
           {"log_level", s.log_level, Choices{{"error", "warning", "notice", "info", "debug"}}}}};
}

}  // namespace hida::daemon
