string:
  bead_distances_m: [0.5, 0.25, .nan]
cameras:
  - id: cam0
    image_size: [640]
  - image_size: [-1, 0]
  - id: cam0
    image_size: {w: 1, h: 2}
