cameras: {count: 2, image_size: [640, 480], focal_length_px: 600}
string: {bead_distances_m: [0, 0.5], motoin: free}
