# The string is re-hung once: two fixed points, each a separate period of the recording.
seed: 5
cameras:
  count: 8
  image_size: [1280, 1024]
  focal_length_px: 1300
string:
  bead_distances_m: [0.25, 0.5, 0.75, 1.0]
hangings:
  - fixed_point_m: [0, 0, 2.5]     # World origin.
    duration_s: 20
  - fixed_point_m: [0.4, -0.3, 2.45]
    duration_s: 20
observations:
  noise_sigma_px: 0.3
