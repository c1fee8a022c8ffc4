// SPDX-License-Identifier: Apache-2.0
// The embedded default room: the text of capture/synthetic/rooms/default.yaml (a test keeps the
// two identical).
#include "capture/synthetic/room_config.h"

namespace plumb::synthetic {

const char kDefaultRoomYaml[] =
    R"yaml(# plumb synthetic capture room (the embedded default; `plumb simulate --room FILE` reads others).
# Room frame: metres, +Z up (against gravity). Results are reported in plumb's world frame:
# origin at the first fixed point, +Z up, +X towards camera 0.
seed: 1                          # Everything random (room, motion, timing, noise) follows it.

cameras:
  count: 8                       # Required. Cameras on a ring around the swing.
  image_size: [1280, 1024]       # Required. [width, height] pixels.
  focal_length_px: 1300          # Required. Nominal fx; fy = fx * (1 + aspect variation).
  ring_radius_m: 2.0             # Horizontal distance of the cameras from the ring axis.
  ring_height_m: 2.2             # Height of the camera centres.
  ring_center_m: [0, 0]          # Horizontal position of the ring axis.
  start_azimuth_deg: 0           # Azimuth of camera 0 around the ring (from +X towards +Y).
  # look_at_m: [0, 0, 1.95]      # Aim point of every camera; default: the swing volume's centre.
  focal_variation: 0.03          # Per-camera variations, drawn uniformly in [-v, +v].
  aspect_variation: 0.002
  principal_point_variation_px: 8
  distortion: [-0.12, 0.05, 0, 0, 0]            # k1 k2 p1 p2 k3 (OpenCV order).
  distortion_variation: [0.03, 0.02, 0.0002, 0.0002, 0]
  azimuth_jitter_deg: 3          # Placement variations.
  position_jitter_m: 0.05
  look_at_jitter_m: 0.05
  roll_jitter_deg: 1
  frame_rate_hz: 30              # Free-running rate of the synthetic backend.
  exposure_us: 3000              # Exposure (motion blur), at most one frame period.
  id_prefix: cam                 # Camera ids: cam0, cam1, ...
  timing:                        # Clocks, for the synchronizer.
    offset_ms: 0                 # Exposure offset of every camera from the trigger.
    offset_spread_ms: 0          # Plus a per-camera offset drawn in [-spread, +spread].
    capture_jitter_ms: 0         # Standard deviation of the exposure time.
    timestamp_bias_ms: 0         # Error of the reported timestamps.
    timestamp_jitter_ms: 0       # Standard deviation of the reported timestamps.
    drop_probability: 0          # Probability that a frame is lost.
    phase: fixed                 # fixed: the offsets above; random: free-running cameras, each
                                 # exposing at its own phase over a whole instant period.
    latency_spread_ms: 0         # Per-camera timestamp latency in [-spread, +spread] (+ the bias).
    own_counters: false          # true: each camera counts its frames from its own random start.
  line_delay_us: 0               # Rolling shutter: row r is exposed r x line delay after row 0.
  overrides: []                  # Per-camera replacements, e.g.
  # - {index: 3, id: side, image_size: [640, 480], fx: 700, fy: 700, cx: 319.5, cy: 239.5,
  #    distortion: [0, 0, 0, 0, 0], position_m: [2, 0, 1.5], look_at_m: [0, 0, 2], roll_deg: 0,
  #    frame_rate_hz: 60, exposure_us: 1000, offset_ms: 2, drop_probability: 0.01,
  #    latency_ms: 3, counter_start: 1000, line_delay_us: 25}

string:
  bead_distances_m: [0.25, 0.5, 0.75, 1.0]   # Required. Metres from the fixed point (0 = a
                                             # visible bead at the fixed point); for a wand,
                                             # from bead 0 at one end, e.g. [0, 0.2, 0.5].
  bead_radius_m: 0.012
  motion: fixed_point            # fixed_point: swings from a fixed point; free: a hand-held wand
                                 # waved through a volume (RIG.yaml string.motion: free).

hangings:                        # One after another; the first fixed point is the world origin.
  - fixed_point_m: [0, 0, 2.5]   # Required for a fixed hanging. Room frame.
    duration_s: 30
  # A wand (motion: free here or in `string`; RIG.yaml then lists each hanging's motion). The
  # world origin is its volume's centre when it comes first. `motion:` pendulum keys ignore it.
  # - motion: free
  #   duration_s: 60
  #   volume_center_m: [0, 0, 1.2]     # Centre of the box the wand's centre sweeps (room frame).
  #   volume_half_size_m: [0.6, 0.6, 0.4]
  #   wave_period_s: 4                 # Typical period of a sweep; the direction turns all round.

motion:
  mode: spherical                # spherical | planar (degenerate) | random_directions
  gravity_mps2: 9.81
  equivalent_length_m: 0         # 0: from the beads (rigid rod, equal bead masses).
  damping_per_s: 0.01
  push_rate_hz: 0.15             # Random pushes that change the swing plane and amplitude.
  push_strength_rad_s: 0.8
  max_swing_angle_deg: 40
  initial_swing_angle_deg: 25
  initial_ellipticity: 0.4       # 0: released at rest (planar until pushed), 1: circular.
  # plane_azimuth_deg: 30        # planar: the swing plane (world frame); default random.
  step_s: 0.005                  # Integrator step (RK4).
  theta_range_deg: [30, 150]     # random_directions: theta and phi ranges (Zhang 2004, §2.5.7), in
  phi_range_deg: [180, 360]      # the frame below.
  direction_frame: first_camera  # first_camera | world

sampling:
  instant_rate_hz: 10            # Instants of `plumb simulate` (a synchronized trigger).
  start_time_ns: 1704067200000000000   # CLOCK_REALTIME of the start (2024-01-01T00:00:00Z).

observations:                    # The noisy OBS of `plumb simulate` (the exact one has none).
  noise_sigma_px: 0.3
  outlier_fraction: 0
  outlier_range_px: [20, 200]
  missing_probability: 0
  border_margin_px: 0
  include_invisible: false

render:
  pixel_format: MONO8            # MONO8 MONO16 RGB8 BGR8 BAYER_RGGB8 YUYV
  background_level: 40           # DN
  texture_amplitude: 12          # DN
  texture_scale_px: 48
  vignetting: 0.25
  background_tint: [1, 1, 1]     # RGB multipliers (colour formats).
  bead_level: 220                # DN at a bead's centre.
  bead_shading: 0.35             # Darkening towards the rim, 0..1.
  bead_color: [1, 1, 1]
  edge_width_px: 1.0             # Anti-aliased edge.
  motion_blur: true
  blur_samples: 8
  read_noise_dn: 2.0             # Sensor noise: sigma^2 = read^2 + shot_gain * level.
  shot_noise_gain: 0.05
  distractors: {count: 1, radius_px: [3, 25], level: 255}   # Lamps, reflective markers.
  occluders: {count: 0, width_px: [20, 80], level: 15}      # Vertical bars in front.
)yaml";

}  // namespace plumb::synthetic
