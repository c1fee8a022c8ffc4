name: solver-1
role: solver
state_directory: /tmp/plumb-state
log_level: warning
string:
  bead_distances_m: [0.0, 0.3, 0.6, 0.9]
cameras:
  - {id: left, backend: aravis, device: "192.168.1.20", image_size: [1280, 1024]}
  - {id: right, backend: v4l2, device: /dev/video0, image_size: [640, 480]}
collection: {instants_per_camera: 500, min_coverage: 0.4, auto_solve: false}
solver: {distortion: full, fix_skew: false, robust_loss: cauchy, num_threads: 1}
publish: {republish_period_s: 0, history: 3, exports: [ros]}
