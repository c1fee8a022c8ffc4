name: capture-a
role: capture
lcm:
  url: "udpm://239.255.76.67:7667?ttl=1"
  channels: {observations: OBS_A}
string:
  bead_distances_m: [0.25, 0.5, 0.75]
backends:
  aravis: {packet_size: auto}
cameras:
  - id: gige0
    backend: aravis
    device: "*"
    pixel_format: MONO8
    roi: [0, 0, 1280, 1024]
    frame_rate_hz: 60
    exposure_us: 2000
    gain_db: 0
    trigger: hardware
    trigger_source: Line1
    buffer_count: 16
    options: {packet_socket: 0}
tracker: {threshold: 40, min_area_px: 3}
persistence: {fsync_every: 1, fsync_interval_s: 0.1}
