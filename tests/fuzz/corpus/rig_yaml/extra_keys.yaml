# A rig with the keys of the open issues and a tracker section.
string:
  bead_distances_m: [0.1, 0.25, 0.5, 0.75, 1.0]
  motion: fixed_point
cameras:
  - {id: "cam a", image_size: [320, 240], shutter: rolling, line_delay_ns: 15000}
  - id: cam_b
    image_size: [4096, 3000]
    shutter: global
tracker:
  min_area_px: 4
