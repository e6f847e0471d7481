# HIDA configuration. Every key is listed with its default; remove a key to keep the default.
# Unknown keys and bad values stop the daemon with a message that names them.

sensor:
  source: auto                 # "auto" = first RealSense camera found; or a recording path (TUM folder, .bag, .sens)
  width: 640                   # depth mode requested from the camera (L515: 640x480 or 1024x768)
  height: 480                  # (its height)
  fps: 30                      # frames per second requested
  ring_capacity: 8             # frames buffered between sensor and tracking threads; oldest dropped when full
  stall_timeout_s: 1.0         # no frame for this long = stalled stream, reported and reconnected
  reconnect_max_s: 5.0         # longest wait between reconnect attempts (back-off doubles up to this)
  disable_free_fall_detection: true  # a belt-worn L515 must not shut its laser when the wearer steps

tracking:
  pyramid_levels: 3            # coarse-to-fine levels of the ICP image pyramid
  icp_iterations: 12           # Gauss-Newton iterations per pyramid level
  max_depth_m: 6.0             # returns farther than this are not used for tracking
  keyframe_translation_m: 0.10 # new keyframe after this much motion ...
  keyframe_rotation_deg: 12.0  # ... or this much rotation
  map_voxel_m: 0.02            # voxel size of the fused map handed to perception
  loss_timeout_s: 0.5          # tracking loss is reported within this time

perception:
  model: models/hida-ddunet-s.safetensors  # network weights; relative paths are from the install's data dir
  max_points: 200000           # map points kept after even downsampling
  voxel_m: 0.02                # map downsampling grid (the network voxelises at its model's own scale)
  threads: 0                   # inference threads; 0 = one per core

guidance:
  range_m: 2.0                 # obstacle-avoidance range ("set range 3 meters" changes it)
  body_width_m: 0.6            # narrowest gap worth suggesting
  ankle_height_m: 0.10         # obstacles are what lies between these heights above the floor
  head_height_m: 1.90          # (upper bound of that band)
  wording: clock               # clock ("two o'clock") or relative ("ahead", "slightly left", ...)
  verbosity: normal            # brief | normal | detailed
  units: metres                # distances in metres (centimetres under 1 m), feet or steps
  step_length_m: 0.7           # one of the wearer's steps, for units: steps (0.3-1.5)
  certain_thresholds: []       # per class (20, ScanNet order): instance score above which an object is named
                               # as certain; [] = the model's own (its metadata, chosen by models/calibrate.py),
                               # for a model without them 0.5 for every class. Above 1: never certain
  maybe_thresholds: []         # the lower score above which it is said as "maybe a table"; below it the object
                               # is only an unnamed obstacle. [] = the model's own, else 0.2 for every class

voice:
  wake_phrase: okay hida       # keyword that starts listening for a command (measured: a lone
                               # "hida" false-accepts hundreds of times an hour; see hida bench voice)
  wake_threshold: 1.0e-20      # keyword-spotting threshold (lower = more sensitive; 1e-23 detected
                               # 97.5 % (1e-20 90 %) with 0 false accepts/h on the tune split, but on
                               # the test hour 95 % and 4/h; 1e-24 4/h, 1e-25 15/h on real speech)
  wake_check: -100             # -100 = off. Else a hit is a wake when the phrase explains its audio
                               # nearly as well as any phones do (log-likelihood ratio per frame, 0 =
                               # as well). Measured: 1e-30 with -2.5 detected 100 % on the tune split
                               # (10 min) but on the test hour 90 % with 6 false accepts/h and 342 ms
                               # latency, so it stays off (hida bench voice --sweep --checks ...)
  capture_device: default      # ALSA device of the headset microphone
  playback_device: default     # ALSA device of the bone-conduction headset
  button_device: ""            # the headset's play/pause key: /dev/hida-button (udev rule); "" = none
  volume: 1.0                  # speech volume (0..2)
  speech_rate_wpm: 175         # speaking rate, words per minute
  listen_timeout_s: 5.0        # how long to wait for a command after the wake word
  scan_duration_s: 20.0        # a scan ends after this long, or when coverage is complete
  confirm_margin: 0.0          # a spoken command whose words beat every other command by less than this
                               # (log-likelihood) is asked back ("Find the desk?") before it is acted on;
                               # at 0, those a rival beat. Chosen on the tune split of `hida bench voice`:
                               # higher values ask much more for few fewer wrong commands

daemon:
  state_dir: /var/lib/hida     # saved scans (systemd's StateDirectory)
  control_socket: /run/hida/control.sock  # hidactl's Unix socket
  max_saved_scans: 20          # oldest saved scans are deleted beyond this count ...
  max_saved_scans_mb: 500      # ... or this total size
  keep_raw_scans: 1            # the newest N scans keep their raw depth and IMU (raw/, ~100 MB each,
                               # counted in the size above) to replay a scan that went wrong; 0: none
  log_level: notice            # error | warning | notice (one line per event) | info | debug
