role: everything
unknown_key: 1
string: {bead_distances_m: [1, 0.5]}
cameras: [{backend: nope, roi: [1, 2]}]
collection: {min_coverage: 2, max_instants: -1}
