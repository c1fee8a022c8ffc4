# The computer simulation of Zhang (2004), §2.5.7: alpha = beta = 1000, u0 = 320, v0 = 240,
# 640x480, a 70 cm stick with the fixed point A at [0, 35, 150] cm in the camera frame, C at the
# middle, 100 random orientations with theta in [pi/6, 5pi/6] and phi in [pi, 2pi].
seed: 1
cameras:
  count: 1
  image_size: [640, 480]
  focal_length_px: 1000
  focal_variation: 0
  aspect_variation: 0
  principal_point_variation_px: 0
  distortion: [0, 0, 0, 0, 0]
  distortion_variation: [0, 0, 0, 0, 0]
  overrides:
    # Camera axes x = +X, y (down) = -Z, z (forward) = +Y: A at (0, 0, 2.5) is then at
    # [0, 0.35, 1.5] in the camera.
    - {index: 0, fx: 1000, fy: 1000, cx: 320, cy: 240, skew: 0, position_m: [0, -1.5, 2.85],
       look_at_m: [0, 0, 2.85], roll_deg: 0}
string:
  bead_distances_m: [0, 0.35, 0.70]   # A (the visible fixed point), C, B.
  bead_radius_m: 0.008
hangings:
  - fixed_point_m: [0, 0, 2.5]
    duration_s: 10                   # 100 instants at 10 Hz.
motion:
  mode: random_directions
  theta_range_deg: [30, 150]
  phi_range_deg: [180, 360]
  direction_frame: first_camera
sampling:
  instant_rate_hz: 10
observations:
  noise_sigma_px: 1.0
  include_invisible: true            # Zhang projects every point, in the image or not.
render:
  distractors: {count: 0}
