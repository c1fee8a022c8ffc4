string:
  bead_distances_m: [0.0, 0.35, 0.70]
cameras:
  - id: cam0
    image_size: [640, 480]
  - id: 1
    image_size: [1280, 1024]
