// SPDX-License-Identifier: Apache-2.0
// Sample messages of every plumb LCM type with known field values, shared by the C++ round-trip
// test and the writer whose bytes the Python test decodes (proto_roundtrip_test.py checks the
// same values).
#pragma once

#include <string>
#include <vector>

#include "plumb/bead_observation_t.hpp"
#include "plumb/calibration_t.hpp"
#include "plumb/command_t.hpp"
#include "plumb/status_t.hpp"
#include "plumb/status_v2_t.hpp"
#include "plumb/status_v4_t.hpp"

namespace plumb::proto_samples {

inline camera_intrinsics_t Intrinsics(int i) {
  camera_intrinsics_t m;
  m.utime = 1700000000000000 + i;
  m.camera_id = "cam" + std::to_string(i);
  m.width = 1280;
  m.height = 1024;
  const double K[9] = {1000.0 + i, 0.25, 640.5, 0, 1001.0 + i, 512.25, 0, 0, 1};
  for (int k = 0; k < 9; ++k) m.K[k] = K[k];
  for (int k = 0; k < 5; ++k) m.K_stddev[k] = 0.1 * (k + 1);
  m.distortion_model = "opencv";
  m.num_distortion = 5;
  m.distortion = {-0.2, 0.05, 0.001, -0.002, 0.0};
  m.distortion_stddev = {1e-3, 2e-3, 1e-5, 2e-5, 0.0};
  return m;
}

inline camera_pose_t Pose(int i) {
  camera_pose_t m;
  m.utime = 1700000000000000 + i;
  m.camera_id = "cam" + std::to_string(i);
  m.q_cam_from_world[0] = 0.5;
  m.q_cam_from_world[1] = 0.5;
  m.q_cam_from_world[2] = -0.5;
  m.q_cam_from_world[3] = 0.5;
  m.t_cam_from_world[0] = 0.1 * i;
  m.t_cam_from_world[1] = -1.25;
  m.t_cam_from_world[2] = 3.5;
  for (int k = 0; k < 36; ++k) m.covariance[k] = (k % 7 == 0) ? 1e-6 * (k / 7 + 1) : 0.0;
  return m;
}

inline calibration_t Calibration() {
  calibration_t m;
  m.utime = 1700000000123456;
  m.calibration_id = 42;
  m.world_frame = "origin at fixed point 0; +Z up";
  m.num_fixed_points = 2;
  m.fixed_points_world = {{0.0, 0.0, 0.0}, {0.5, -0.25, 0.125}};
  m.num_cameras = 3;
  for (int i = 0; i < 3; ++i) {
    m.intrinsics.push_back(Intrinsics(i));
    m.poses.push_back(Pose(i));
    m.rms_px.push_back(0.3 + 0.01 * i);
  }
  m.rms_px_overall = 0.31;
  m.bead_spacing_error_pct = 0.12;
  m.bead_spacing_error_mm = 0.36;
  m.num_instants = 1500;
  m.num_observations = 48000;
  m.status = calibration_t::STATUS_WARNINGS;
  m.num_warnings = 1;
  m.warnings = {"cam2: weak coverage (38% of the image)"};
  return m;
}

inline bead_observation_t BeadObservation() {
  bead_observation_t m;
  m.utime = 1700000000000777;
  m.camera_id = "cam7";
  m.source = "capture-host-a";
  m.frame_sequence = 123456789;
  m.timestamp_ns = 1700000000000777001;
  m.hanging = 1;
  m.num_beads = 4;
  m.bead_index = {0, 1, 3, 4};
  m.u = {100.5, 200.25, 300.125, 400.0625};
  m.v = {50.5, 60.25, 70.125, 80.0625};
  m.sigma_px = {0.05f, 0.04f, 0.06f, 0.05f};
  m.quality = {1.0f, 0.9f, 0.8f, 0.7f};
  return m;
}

inline status_t Status() {
  status_t m;
  m.utime = 1700000000000999;
  m.source = "plumbd@room1";
  m.state = status_t::STATE_COLLECTING;
  m.message = "collecting";
  m.progress = 0.5f;
  m.instants_collected = 750;
  m.instants_target = 1500;
  m.last_calibration_id = -1;
  m.num_cameras = 2;
  m.camera_ids = {"cam0", "cam1"};
  m.frames = {1000, 998};
  m.drops = {0, 2};
  m.observations = {740, 700};
  m.coverage = {0.75f, 0.5f};
  m.bad_messages = 3;
  m.num_warnings = 0;
  return m;
}

inline status_v2_t StatusV2() {
  status_v2_t m;
  m.utime = 1700000000000999;
  m.source = "plumbd@room1";
  m.state = status_v2_t::STATE_COLLECTING;
  m.message = "collecting";
  m.progress = 0.5f;
  m.instants_collected = 750;
  m.instants_target = 1500;
  m.last_calibration_id = -1;
  m.num_cameras = 2;
  m.camera_ids = {"cam0", "cam1"};
  m.frames = {1000, 998};
  m.drops = {0, 2};
  m.observations = {740, 700};
  m.coverage = {0.75f, 0.5f};
  m.bad_messages = 3;
  m.num_warnings = 0;
  m.incomplete = {0, 1};
  m.frame_rate_hz = {60.0f, 59.9f};
  m.camera_state = {status_v2_t::CAMERA_RUNNING, status_v2_t::CAMERA_FAILED};
  return m;
}

// status_v4_t: StatusV2()'s fields, refusal and fault counters, the second camera lost.
inline status_v4_t StatusV4() {
  const status_v2_t v2 = StatusV2();
  status_v4_t m;
  m.utime = v2.utime;
  m.source = v2.source;
  m.state = v2.state;
  m.message = v2.message;
  m.progress = v2.progress;
  m.instants_collected = v2.instants_collected;
  m.instants_target = v2.instants_target;
  m.last_calibration_id = v2.last_calibration_id;
  m.num_cameras = v2.num_cameras;
  m.camera_ids = v2.camera_ids;
  m.frames = v2.frames;
  m.drops = v2.drops;
  m.observations = v2.observations;
  m.coverage = v2.coverage;
  m.bad_messages = v2.bad_messages;
  m.num_warnings = 1;
  m.warnings = {"camera 'cam1' lost since 2023-11-14T22:13:20Z"};
  m.incomplete = v2.incomplete;
  m.frame_rate_hz = v2.frame_rate_hz;
  m.camera_state = v2.camera_state;
  m.refused_unsigned = 4;
  m.refused_bad_signature = 1;
  m.refused_wrong_key = 0;
  m.refused_replayed = 2;
  m.refused_stale = 0;
  m.refused_malformed = 1;
  m.control_commands = 3;
  m.clock_steps_back = 1;
  m.clock_steps_forward = 0;
  m.clock_stalled = 12;
  m.clock_offset = 0;
  m.waiting_dropped = 0;
  m.lcm_receive_drops = 17;
  m.reopens = {0, 2};
  m.lost_since_utime = {0, 1700000000000000};
  return m;
}

inline command_t Command() {
  command_t m;
  m.utime = 1700000000001000;
  m.request_id = 77;
  m.target = "";
  m.command = command_t::SOLVE;
  m.argument = "";
  return m;
}

template <typename T>
std::vector<uint8_t> Encode(const T& msg) {
  std::vector<uint8_t> bytes(msg.getEncodedSize());
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

}  // namespace plumb::proto_samples
