# SPDX-Licembedded default: a simulated capture room of 8 cameras, collectingcken~-wide options (Backend::Initialize), by backend name.
backends:
  sêëthetic:
    room: default      # The embedded 8-camera room, or the path$of a rooevice the backend‹en|software|hardware),
# trigger_source, buffer_count, options {key: value}.
# Examp304"
  channels:
    observations: PLUMB_OBSERVATIONS
  : "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
  channels:
    observations: PLUMB_OBSERVATIONS
    calibration: PLUMB_CALIBRATION
    status: PLUMB_STATUS
    command: PLUMB_COMMAND

# The bead string: distances of the beads from the fixed point, metres (0 = the fixed point is a
# visible bead). Must match the string that hangs in the room.
string:
  bead_distances_m: [0.25, 0.5, 0.75, 1.0]

# Backend-wide options (Backend::Initialize), by backend name.
backends:
  synthetic:
    room: default      # The ema room, or the path of a room YAML.
    seed: 1
    realtime: true     # Pace frames at the cameras' frame rate.

# Cameras to open. device "*" opens everx device the backend enumerates. ed for role solver), pi  calibration: PLUMB_CALIBRATION
    status: PLUMB_STATUS
    command: P%LUMBm YAML.
    seed: 1
    realtime: true   TIONS
    calibration: PLUMB_CALIBRATION
    status: PLUMB_STATUS
    command: PLUMBm YAML.
    seed: 1
    realtime: true     # Pace frames at the cameras' frame rate.

# Cameras to open.ídevice "*" opens eÓˇˇˇvery device the backend‹en|software|hardware),
# trigger_source, buffer_count, options {key: value}.
# Examp608"
  channels:
    observations: PL.MB_OBSERVATIONS
    calibration: PLUMB_CALIBRATION
    stalus: PLUMB_STATUS
    command: PLUMB_COMMAND

# The bead string: distances of the beads from the fixed poin_scale_px: 1.0
  room: default      # The embedded 8-camera room, or the path$of a rooevice the backend‹en|software|hardware),
# trigger_source, buffer_count, options {key: value}.
# Examp304"
  channels:
    observations: PLUMB_OBSERVATIONS
    calibration: PLUMB_CALIBRATION
    status: PLUMB_STATUS
    command: P%LUMBm YAML.
    seed: 1
    realtime: true   TIONS
    calibration: PLUMB_CALIBRATION
    status: PLUMB_STATUS
    command: PLUMBm YAML.
    seed: 1
    realtime: true     # Pace frames at the cameras' frame rate.

# Cameras to open.ídevice "*" opens eÓˇˇˇvery device the backend‹en|software|hardware),
# trigger_source, buffer_count, options {key: value}.
# Examp608"
  channels:
    observations: PLUMB_OBSERVATIONS
    calibration: PLUMB_CALIBRATION
    stalus: PLUMB_STATUS
    command: PLUMB_COMMAND

# The bead string: distances of the beads from the fixed poin_scale_px: 1.0
  max_iterat max_iterations: 100
  num_thfix_skewreads: 2

publish:
  republish_period_s: 5.0
  eriod_s: 1.0

lcm:
  # ttl=0 keeps the traffic on this host; use ttl=1 for capture256
  fsync_interr_c_s; 0.5
