# SPDX-License-Identifier: Apache-2.0
# plumbd configuration (/etc/plumb/plumbd.yaml). This file is also compiled into plumbd as its
# embedded default: a simulated capture room of 8 cameras, collecting, solving and publishing in
# one process. For a real room, replace `cameras` and `backends` (see the comments below).

# Instance name: status_t.source and the target of command_t.
name: plumbd
# all = cameras + trackers + solver; capture = cameras + trackers, publishing observations;
# solver = subscribes to the observations of any number of capture hosts and calibrates.
role: all
state_directory: /var/lib/plumb
log_level: info
status_period_s: 1.0

lcm:
  # ttl=0 keeps the traffic on this host; use ttl=1 for capture hosts on the same LAN.
  url: "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
  channels:
    observations: PLUMB_OBSERVATIONS
    calibration: PLUMB_CALIBRATION
    # status_t (release 1's layout) here, for its clients; status_v2_t, status_v3_t and
    # status_v4_t (the current one) on <status>_V2, _V3 and _V4 (proto/README.md).
    status: PLUMB_STATUS
    command: PLUMB_COMMAND

# The bead string: distances of the beads from the fixed point, metres (0 = the fixed point is a
# visible bead). Must match the string that hangs in the room.
string:
  bead_distances_m: [0.25, 0.5, 0.75, 1.0]

# Backend-wide options (Backend::Initialize), by backend name.
backends:
  synthetic:
    room: default      # The embedded 8-camera room, or the path of a room YAML.
    seed: 1
    realtime: true     # Pace frames at the cameras' frame rate.

# Cameras to open. device "*" opens every device the backend enumerates. Per camera: id,
# backend, device, image_size [w, h] (required for role solver), pixel_format, roi
# [x, y, w, h], frame_rate_hz, exposure_us, gain_db, trigger (free_run|software|hardware),
# trigger_source, buffer_count, options {key: value}.
# Example for a GigE camera:  - {id: left, backend: aravis, device: "192.168.1.20",
#                                pixel_format: MONO8, frame_rate_hz: 60, trigger: hardware}
cameras:
  - backend: synthetic
    device: "*"

# Tracker options (see `plumb track --help`); empty = bright beads on a dark background.
tracker: {}

collection:
  instants_per_camera: 300   # Stop when every camera has seen the string this often...
  min_coverage: 0.0          # ...and its beads have hit this fraction of the image grid.
  coverage_grid: 8
  max_instants: 20000
  min_beads: 3
  min_instant_interval_s: 0.0
  sync_tolerance_s: 0.004
  grouping: timestamp        # timestamp (triggered/synchronized) | nearest (free-running cameras)
  frame_period_s: 0          # nearest: the cameras' frame period (0 = measured)
  auto_solve: true           # Solve and publish as soon as the targets are reached.
  start_on_boot: true        # Start collecting when plumbd starts (else wait for `plumb ctl start`).

solver:
  # auto: one camera estimates the smallest of none < k1 < k1k2 < k1k2p1p2 that no larger one
  # beats, several cameras k1 k2 p1 p2 (a lens' tangential part left out goes into the principal
  # point); auto:MODEL selects within MODEL; or a MODEL: none | k1 | k1k2 | k1k2k3 | k1k2p1p2 |
  # full | a list such as k1,p1,p2.
  distortion: auto
  fix_skew: true
  robust_loss: huber         # none | huber | cauchy
  robust_loss_scale_px: 1.0
  max_iterations: 100
  num_threads: 2
  # The bundle's time model. synchronized: every camera exposes at the instant (triggered
  # cameras; their stamps may be host arrival times, whose jitter must not be taken for
  # exposure times). continuous: free-running cameras, each camera's clock offset and line delay
  # estimated from its frames' stamps. auto: synchronized when every camera has trigger
  # software|hardware and grouping is timestamp, else continuous (role solver: set the cameras'
  # trigger here or this key for triggered capture hosts).
  timing: auto

publish:
  republish_period_s: 5.0
  history: 20
  exports: [opencv, ros, kalibr, colmap]

persistence:
  fsync_every: 256
  fsync_interval_s: 0.5

# Who may command this daemon and feed it observations (proto/README.md, "Signed messages").
security:
  # `plumb ctl` talks to plumbd over this Unix socket (mode 0660: its owner and group may use
  # it). "" = $RUNTIME_DIRECTORY/plumbd.sock under systemd (/run/plumb/plumbd.sock), none = off.
  control_socket: ""
  # HMAC-SHA256 key shared by the room's capture hosts, solver and clients that command over
  # LCM: `openssl rand -hex 32 > /etc/plumb/plumbd.key; chmod 600 /etc/plumb/plumbd.key`,
  # owned by plumb (refused when group or others may read it). "" = no key: LCM commands are
  # not obeyed, and only this process's own cameras' observations are accepted (role all).
  key_file: ""
  # Closed networks only: obey unsigned command_t / accept unsigned bead_observation_t over LCM
  # (a warning at every start says so).
  allow_unsigned_commands: false
  allow_unsigned_observations: false
  replay_window_s: 30        # Signed messages older or newer than this are refused.
  nonce_cache_size: 100000   # Nonces remembered against replay.


# The live page (http://127.0.0.1:8470/): per camera its coverage map, counts, frame rate, drops
# and state; the cameras' co-visibility; the progress; after a solve the verdict and the report
# (/report). JSON of the same at /api/status. Read-only unless security.key_file is set: then
# start/stop/solve buttons, each command signed in the browser with a key derived from that key
# (the operator pastes the key file's text once per tab). Served by the solver (role all/solver).
http:
  enabled: true
  address: 127.0.0.1         # This host only; 0.0.0.0 serves every interface (no password!).
  port: 8470                 # 0 = an ephemeral port (the log names the one bound).
  threads: 2
  max_request_bytes: 8192    # Request line + headers + body; a larger request is refused.
  timeout_s: 5

# After every solve: calibration.json + observations.csv of the solve and report.html (the
# `plumb report` generator, Python with matplotlib) in the calibration's folder of the state
# directory, served at /report. A report that cannot be made is a warning, never a failed solve.
report:
  enabled: true
  python: ""                 # "" = $PLUMB_PYTHON, else the one plumb was built with, else python3.
  package_dir: ""            # "" = $PLUMB_REPORT_DIR, else share/plumb/python, else the source tree.
  timeout_s: 120

# After a calibration, whatever the cameras keep tracking is checked against it: a camera whose
# residuals are systematically off (bumped) is flagged (status warning, event, page) and, with
# repair, its pose is re-solved against the others and published as a new calibration.
watch:
  enabled: true
  repair: true
  window_instants: 60        # Instants of a camera's test.
  confirm_instants: 5        # Failed tests in a row that flag it.
  false_alarm_probability: 1.0e-9
  systematic_px: 0.1         # Median residual a correct calibration still shows, pixels.
  repair_instants: 150       # Instants the repaired pose is fitted to.
  track_interval_s: 0.1      # Role all, idle: one frame per camera tracked per interval, s.
