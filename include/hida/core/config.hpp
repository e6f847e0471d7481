// HIDA's configuration: config/hida.yaml, every key documented there. Loading rejects unknown
// keys and bad values by name ("tracking.pyramid_levels: expected an integer in [1, 6], got
// 'x'"), so a typo never silently becomes a default.
#pragma once

#include <string>
#include <vector>

namespace hida {

// The most worker threads a setting (perception.threads) or a --threads option may ask for:
// more than any wearable has cores, few enough that creating them cannot exhaust the process.
constexpr int kMaxThreads = 256;

struct Config {
  struct Sensor {
    std::string source = "auto";  // "auto" = first camera found, else a recording path
    int width = 640;
    int height = 480;
    int fps = 30;
    int ring_capacity = 8;          // frames held between sensor and tracking threads
    double stall_timeout_s = 1.0;   // no frame for this long = stalled stream
    double reconnect_max_s = 5.0;   // cap of the reconnect back-off
    bool disable_free_fall_detection = true;  // belt-worn: walking jolts must not shut the laser
  } sensor;

  struct Tracking {
    int pyramid_levels = 3;
    int icp_iterations = 12;        // per pyramid level
    double max_depth_m = 6.0;       // farther returns are too noisy to track on
    double keyframe_translation_m = 0.10;
    double keyframe_rotation_deg = 12.0;
    double map_voxel_m = 0.02;
    double loss_timeout_s = 0.5;    // report tracking loss within this
  } tracking;

  struct Perception {
    std::string model = "models/hida-ddunet-s.safetensors";
    int max_points = 200000;
    double voxel_m = 0.02;
    int threads = 0;                // 0 = one per core
  } perception;

  struct Guidance {
    // The obstacle-avoidance ranges the config, the spoken and the typed "set range" accept.
    static constexpr double kMinRangeM = 0.3, kMaxRangeM = 10.0;
    double range_m = 2.0;           // obstacle-avoidance range
    double body_width_m = 0.6;      // narrowest gap worth suggesting
    double ankle_height_m = 0.10;   // occupancy band above the floor ...
    double head_height_m = 1.90;    // ... that a walking person collides with
    std::string wording = "clock";  // "clock" (two o'clock) or "relative" (ahead / left / ...)
    std::string verbosity = "normal";  // "brief" | "normal" | "detailed"
    // Per class (ScanNet's 20, in kClasses order): the instance score above which an object is
    // named as certain, and the lower one above which it is said as "maybe". Empty: the model's
    // own (its weights file's metadata), else guidance's documented default.
    std::vector<double> certain_thresholds;
    std::vector<double> maybe_thresholds;
  } guidance;

  struct Voice {
    std::string wake_phrase = "okay hida";  // chosen by `hida bench voice --sweep`
    double wake_threshold = 1e-20;
    double wake_check = -100;  // wake check: log-likelihood ratio per frame; -100 = no check
    std::string capture_device = "default";
    std::string playback_device = "default";
    std::string button_device = "";  // /dev/input/event* of the headset, "" = none
    double volume = 1.0;
    int speech_rate_wpm = 175;
    double listen_timeout_s = 5.0;  // waiting for a command after the wake word
  } voice;

  struct Daemon {
    std::string state_dir = "/var/lib/hida";
    std::string control_socket = "/run/hida/control.sock";
    double scan_duration_s = 20.0;
    int max_saved_scans = 20;
    int max_saved_scans_mb = 500;
    std::string log_level = "warning";
  } daemon;
};

// Parses YAML text; `origin` names the source in error messages. Keys that are absent keep
// their defaults. Throws hida::Error naming every unknown key or bad value.
Config parse_config(const std::string& yaml_text, const std::string& origin);
Config load_config(const std::string& path);
// A data file named in the config (the model): a relative path is looked for in the working
// directory (a source checkout), then in the install's data directory (/usr/share/hida).
std::string resolve_data_path(const std::string& path);
// Every key as "section.key", in file order (what config/hida.yaml must document).
std::vector<std::string> config_keys();

}  // namespace hida
