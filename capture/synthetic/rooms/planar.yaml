# The degenerate case: the string swings in one vertical plane (never pushed out of it).
# Every 1D-calibration solver must refuse this data with a clear reason.
seed: 3
cameras:
  count: 8
  image_size: [1280, 1024]
  focal_length_px: 1300
string:
  bead_distances_m: [0.25, 0.5, 0.75, 1.0]
hangings:
  - fixed_point_m: [0, 0, 2.5]
    duration_s: 30
motion:
  mode: planar
  plane_azimuth_deg: 30          # World frame: from +X (towards camera 0).
  push_rate_hz: 0.2              # Pushes change only the amplitude.
observations:
  noise_sigma_px: 0.3
