# A less tidy lab: six colour cameras of two sizes, unsynchronized clocks, dropped frames,
# orange beads, two lamps and a pole per camera.
seed: 11
cameras:
  count: 6
  image_size: [1280, 1024]
  focal_length_px: 1250
  ring_radius_m: 2.3
  ring_height_m: 2.0
  frame_rate_hz: 30
  exposure_us: 5000
  timing:
    offset_spread_ms: 8
    capture_jitter_ms: 0.2
    timestamp_jitter_ms: 0.5
    drop_probability: 0.02
  overrides:
    - {index: 2, image_size: [640, 480], fx: 620, fy: 620}
    - {index: 5, image_size: [640, 480], fx: 600, fy: 601, frame_rate_hz: 60, exposure_us: 2000}
string:
  bead_distances_m: [0, 0.3, 0.6, 0.9, 1.2]
  bead_radius_m: 0.015
hangings:
  - fixed_point_m: [0.1, 0.2, 2.6]
    duration_s: 40
motion:
  push_rate_hz: 0.25
observations:
  noise_sigma_px: 0.5
  outlier_fraction: 0.01
  missing_probability: 0.02
render:
  pixel_format: RGB8
  background_tint: [0.9, 1.0, 0.8]
  bead_color: [1.0, 0.55, 0.1]
  read_noise_dn: 3
  shot_noise_gain: 0.2
  distractors: {count: 2, radius_px: [10, 30], level: 255}
  occluders: {count: 1, width_px: [15, 40], level: 20}
