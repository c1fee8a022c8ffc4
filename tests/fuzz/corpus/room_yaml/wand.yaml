# A capture room calibrated with a hand-held wand (Vicon / OptiTrack style): 8 cameras on a ring
# looking at the volume, a 3-bead wand of 0.5 m (unequal gaps: the tracker tells its ends) waved
# for 60 s. `plumb simulate --room capture/synthetic/rooms/wand.yaml --out DIR` then
# `plumb solve --observations DIR/OBS_noisy.csv --rig DIR/RIG.yaml --out CALIB.json --synchronized`
# (the cameras are triggered; without --synchronized the continuous-time model also estimates
# each camera's clock offset, as free-running cameras filming a wand need).
seed: 1
cameras:
  count: 8
  image_size: [1280, 1024]
  focal_length_px: 1100
  ring_radius_m: 2.5
  ring_height_m: 2.2
string:
  bead_distances_m: [0, 0.2, 0.5]
  bead_radius_m: 0.012
  motion: free
hangings:
  - duration_s: 60
    volume_center_m: [0, 0, 1.2]
    volume_half_size_m: [0.6, 0.6, 0.4]
    wave_period_s: 4
observations: {noise_sigma_px: 0.3}
