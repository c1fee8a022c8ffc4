cameras: {count: 2, image_size: [640, 480], focal_length_px: 600}
string: {bead_distances_m: [0, 0.25, 0.5], motion: fixed_point}
hangings:
  - {fixed_point_m: [0, 0, 2.5], duration_s: 5}
  - {motion: free, duration_s: 5, volume_center_m: [0, 0, 1.2], volume_half_size_m: [0.5, 0.5, 0.3], wave_period_s: 3}
