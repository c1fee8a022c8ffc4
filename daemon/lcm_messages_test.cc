// SPDX-License-Identifier: Apache-2.0
// Tests of the LCM boundary: every message round-trips through the safe decoders; truncated,
// random and hostile packets (valid fingerprint, lying length fields) are refused without a
// crash or a huge allocation; field validation; Calibration <-> calibration_t.
#include "daemon/lcm_messages.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "proto/proto_samples.h"

namespace plumb::plumbd {
namespace {

bead_observation_t SampleObservation() {
  BeadObservation o;
  o.camera_id = "cam3";
  o.frame_sequence = 77;
  o.timestamp_ns = 1700000000123456789;
  for (int b = 0; b < 4; ++b) {
    DetectedBead d;
    d.bead = b;
    d.uv = Eigen::Vector2d(100.25 * (b + 1), 50.5 + b);
    d.sigma_px = 0.05;
    d.quality = 0.9f;
    o.beads.push_back(d);
  }
  return ToLcm(o, "host-a", 2, 42);
}

command_t SampleCommand() {
  command_t c;
  c.utime = 1;
  c.request_id = 9;
  c.target = "plumbd";
  c.command = command_t::SOLVE;
  c.argument = "";
  return c;
}

Calibration SampleCalibration() {
  Calibration c;
  c.world_frame = "origin at the fixed point, +Z up";
  c.fixed_points_world = {Eigen::Vector3d(0, 0, 0)};
  for (int i = 0; i < 3; ++i) {
    CameraCalibration cc;
    cc.camera = {"cam" + std::to_string(i), 1280, 1024};
    cc.intrinsics.fx = 1000 + i;
    cc.intrinsics.fy = 1001 + i;
    cc.intrinsics.cx = 640.5;
    cc.intrinsics.cy = 511.5;
    cc.intrinsics.skew = 0.1;
    cc.intrinsics.dist = {-0.1, 0.01, 0.001, -0.001, 0.0};
    cc.intrinsics_stddev = {0.5, 0.5, 0.3, 0.3, 0.0};
    cc.cam_from_world.rotation =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * i + 0.1, Eigen::Vector3d(1, 2, 3).normalized()));
    cc.cam_from_world.translation = Eigen::Vector3d(0.1 * i, -0.5, 3.0);
    cc.pose_covariance = Eigen::Matrix<double, 6, 6>::Identity() * 1e-6;
    cc.rms_px = 0.2 + i;
    cc.calibrated = true;
    c.cameras.push_back(cc);
  }
  c.rms_px = 0.31;
  c.bead_spacing_error_pct = 0.12;
  c.bead_spacing_error_mm = 0.3;
  c.num_instants = 1500;
  c.num_observations = 40000;
  c.success = true;
  return c;
}

TEST(LcmMessagesTest, RoundTripsThroughTheSafeDecoders) {
  const auto obs = Encode(SampleObservation());
  auto o = DecodeBeadObservation(obs.data(), static_cast<int>(obs.size()));
  ASSERT_TRUE(o.ok()) << o.status().ToString();
  EXPECT_EQ(o->camera_id, "cam3");
  EXPECT_EQ(o->hanging, 2);
  EXPECT_EQ(o->num_beads, 4);
  EXPECT_DOUBLE_EQ(o->u[3], 401.0);
  EXPECT_TRUE(CheckObservation(*o, 4).ok());
  const BeadObservation back = ToBeadObservation(*o);
  EXPECT_EQ(back.timestamp_ns, 1700000000123456789);
  EXPECT_EQ(back.beads[2].bead, 2);

  const auto cmd = Encode(SampleCommand());
  auto c = DecodeCommand(cmd.data(), static_cast<int>(cmd.size()));
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->request_id, 9);
  EXPECT_TRUE(CheckCommand(*c).ok());

  const auto cal = Encode(ToLcm(SampleCalibration(), 5, 123));
  auto m = DecodeCalibration(cal.data(), static_cast<int>(cal.size()));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->calibration_id, 5);
  EXPECT_EQ(m->status, +calibration_t::STATUS_OK);

  status_v2_t s;
  s.source = "x";
  s.message = "collecting";
  s.num_cameras = 2;
  s.camera_ids = {"a", "b"};
  s.frames = {1, 2};
  s.drops = {0, 1};
  s.observations = {3, 4};
  s.coverage = {0.5f, 0.25f};
  s.incomplete = {0, 7};
  s.frame_rate_hz = {60.0f, 59.5f};
  s.camera_state = {status_v2_t::CAMERA_RUNNING, status_v2_t::CAMERA_FAILED};
  s.num_warnings = 1;
  s.warnings = {"w"};
  const auto st = Encode(s);
  auto sd = DecodeStatusV2(st.data(), static_cast<int>(st.size()));
  ASSERT_TRUE(sd.ok()) << sd.status().ToString();
  EXPECT_EQ(sd->camera_ids[1], "b");
  EXPECT_EQ(sd->incomplete[1], 7);
  EXPECT_EQ(sd->frame_rate_hz[1], 59.5f);
  EXPECT_EQ(sd->camera_state[1], +status_v2_t::CAMERA_FAILED);
  // Cut anywhere inside the new per-camera arrays: refused, never read past the end.
  for (size_t cut = st.size() - 40; cut < st.size(); ++cut) {
    EXPECT_FALSE(DecodeStatusV2(st.data(), static_cast<int>(cut)).ok()) << cut;
  }
}

status_v2_t SampleStatus() {
  status_v2_t s{};  // lcm-gen leaves numeric fields uninitialized.
  s.utime = 1700000000000001;
  s.source = "capture-b";
  s.state = status_v2_t::STATE_COLLECTING;
  s.message = "collecting";
  s.progress = 0.25f;
  s.instants_collected = 12;
  s.instants_target = 300;
  s.last_calibration_id = 4;
  s.num_cameras = 2;
  s.camera_ids = {"a", "b"};
  s.frames = {100, 200};
  s.drops = {1, 2};
  s.observations = {30, 40};
  s.coverage = {0.5f, 0.75f};
  s.bad_messages = 3;
  s.num_warnings = 1;
  s.warnings = {"w"};
  s.incomplete = {5, 6};
  s.frame_rate_hz = {30.0f, 29.5f};
  s.camera_state = {status_v2_t::CAMERA_RUNNING, status_v2_t::CAMERA_ENDED};
  return s;
}

// Release 1's layout keeps every field it has; the capture health is not known in it.
TEST(LcmMessagesTest, ReleaseOneStatusDecodesWithUnknownCaptureHealth) {
  const status_v2_t s = SampleStatus();
  const auto v1 = Encode(ToStatusV1(s));
  auto old = DecodeStatus(v1.data(), static_cast<int>(v1.size()));
  ASSERT_TRUE(old.ok()) << old.status().ToString();
  EXPECT_FALSE(DecodeStatusV2(v1.data(), static_cast<int>(v1.size())).ok());
  auto any = DecodeAnyStatus(v1.data(), static_cast<int>(v1.size()));
  ASSERT_TRUE(any.ok()) << any.status().ToString();
  EXPECT_FALSE(any->extended);
  const status_v2_t& r = any->status;
  EXPECT_EQ(r.utime, s.utime);
  EXPECT_EQ(r.source, s.source);
  EXPECT_EQ(r.state, s.state);
  EXPECT_EQ(r.message, s.message);
  EXPECT_EQ(r.progress, s.progress);
  EXPECT_EQ(r.instants_collected, s.instants_collected);
  EXPECT_EQ(r.instants_target, s.instants_target);
  EXPECT_EQ(r.last_calibration_id, s.last_calibration_id);
  EXPECT_EQ(r.camera_ids, s.camera_ids);
  EXPECT_EQ(r.frames, s.frames);
  EXPECT_EQ(r.drops, s.drops);
  EXPECT_EQ(r.observations, s.observations);
  EXPECT_EQ(r.coverage, s.coverage);
  EXPECT_EQ(r.bad_messages, s.bad_messages);
  EXPECT_EQ(r.warnings, s.warnings);
  EXPECT_EQ(r.incomplete, (std::vector<int64_t>{0, 0}));
  EXPECT_EQ(r.frame_rate_hz, (std::vector<float>{0.0f, 0.0f}));
  EXPECT_EQ(r.camera_state,
            (std::vector<int8_t>{status_v2_t::CAMERA_UNKNOWN, status_v2_t::CAMERA_UNKNOWN}));
  for (size_t n = 0; n < v1.size(); ++n) {
    EXPECT_FALSE(DecodeAnyStatus(v1.data(), static_cast<int>(n)).ok()) << n;
  }

  const auto v2 = Encode(s);
  any = DecodeAnyStatus(v2.data(), static_cast<int>(v2.size()));
  ASSERT_TRUE(any.ok()) << any.status().ToString();
  EXPECT_TRUE(any->extended);
  EXPECT_EQ(Encode(any->status), v2);
  const auto command = Encode(SampleCommand());
  EXPECT_FALSE(DecodeAnyStatus(command.data(), static_cast<int>(command.size())).ok());
}

// The legacy copy on the status channel: release 1's layout, with the deprecation notice
// naming the new channel; status_v2_t does not decode it.
TEST(LcmMessagesTest, LegacyStatusMessageIsReleaseOnesLayoutWithTheNotice) {
  const status_v2_t s = SampleStatus();
  const std::vector<uint8_t> legacy = LegacyStatusMessage(s, "ROOM_STATUS");
  EXPECT_FALSE(DecodeStatusV2(legacy.data(), static_cast<int>(legacy.size())).ok());
  auto v1 = DecodeStatus(legacy.data(), static_cast<int>(legacy.size()));
  ASSERT_TRUE(v1.ok()) << v1.status().ToString();
  ASSERT_EQ(v1->warnings.size(), 2u);
  EXPECT_EQ(v1->num_warnings, 2);
  EXPECT_EQ(v1->warnings.front(), "w");
  EXPECT_EQ(v1->warnings.back().rfind("deprecated: ROOM_STATUS ", 0), 0u) << v1->warnings.back();
  EXPECT_NE(v1->warnings.back().find("status_v2_t on ROOM_STATUS_V2"), std::string::npos);
  EXPECT_EQ(v1->source, s.source);
  EXPECT_EQ(v1->frames, s.frames);
  EXPECT_EQ(v1->drops, s.drops);
  EXPECT_EQ(v1->observations, s.observations);
}

TEST(LcmMessagesTest, VersionedChannels) {
  EXPECT_EQ(VersionedChannel("PLUMB_STATUS", 1), "PLUMB_STATUS");
  EXPECT_EQ(VersionedChannel("PLUMB_STATUS", 2), "PLUMB_STATUS_V2");
  EXPECT_EQ(VersionedChannel("ROOM1_CALIBRATION", 3), "ROOM1_CALIBRATION_V3");
}

TEST(LcmMessagesTest, CalibrationConversionIsExact) {
  const Calibration c = SampleCalibration();
  const Calibration back = FromLcm(ToLcm(c, 7, 99));
  ASSERT_EQ(back.cameras.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const auto& a = c.cameras[static_cast<size_t>(i)];
    const auto& b = back.cameras[static_cast<size_t>(i)];
    EXPECT_EQ(a.camera.id, b.camera.id);
    EXPECT_EQ(b.camera.width, 1280);
    EXPECT_NEAR((a.intrinsics.K() - b.intrinsics.K()).norm(), 0, 1e-12);
    for (int k = 0; k < 5; ++k) EXPECT_DOUBLE_EQ(a.intrinsics.dist[k], b.intrinsics.dist[k]);
    EXPECT_NEAR(a.cam_from_world.rotation.angularDistance(b.cam_from_world.rotation), 0, 1e-12);
    EXPECT_NEAR((a.cam_from_world.translation - b.cam_from_world.translation).norm(), 0, 1e-15);
    EXPECT_DOUBLE_EQ(a.intrinsics_stddev[0], b.intrinsics_stddev[0]);
    EXPECT_DOUBLE_EQ(a.pose_covariance(3, 3), b.pose_covariance(3, 3));
    EXPECT_DOUBLE_EQ(a.rms_px, b.rms_px);
  }
  EXPECT_EQ(back.calibration_id, "7");
  EXPECT_DOUBLE_EQ(back.bead_spacing_error_pct, 0.12);

  Calibration failed = c;
  failed.success = false;
  failed.message = "planar swing";
  const calibration_t f = ToLcm(failed, 8, 1);
  EXPECT_EQ(f.status, +calibration_t::STATUS_FAILED);
  ASSERT_GE(f.num_warnings, 1);
  EXPECT_EQ(f.warnings[0], "planar swing");
  Calibration warned = c;
  warned.cameras[1].warnings.push_back("weak coverage");
  const calibration_t w = ToLcm(warned, 9, 1);
  EXPECT_EQ(w.status, +calibration_t::STATUS_WARNINGS);
  EXPECT_EQ(w.warnings.at(0), "cam1: weak coverage");
}

// SampleCalibration() with what release 2 adds: clocks (cam1 with a rolling shutter, cam2 not
// estimated) and one suggested hanging.
Calibration SampleCalibrationV2() {
  Calibration c = SampleCalibration();
  c.cameras[0].time_offset_ns = 0.0;
  c.cameras[0].time_offset_stddev_ns = 0.0;
  c.cameras[0].line_delay_ns = 0.0;
  c.cameras[0].line_delay_stddev_ns = 0.0;
  c.cameras[1].camera.shutter = Shutter::kRolling;
  c.cameras[1].time_offset_ns = -4125.5;
  c.cameras[1].time_offset_stddev_ns = 38.25;
  c.cameras[1].line_delay_ns = 14812.0;
  c.cameras[1].line_delay_stddev_ns = 9.5;
  SuggestedHanging h;
  h.fixed_point_world = Eigen::Vector3d(0.75, -0.5, 2.5);
  h.predicted_mean_center_stddev_m = 0.0011;
  h.predicted_max_center_stddev_m = 0.0023;
  h.current_mean_center_stddev_m = 0.0019;
  h.current_max_center_stddev_m = 0.0041;
  h.cameras_gaining = {"cam2", "cam0"};
  c.suggested_hangings.push_back(h);
  return c;
}

TEST(LcmMessagesTest, CalibrationV2CarriesClocksSuggestionsAndReason) {
  const Calibration c = SampleCalibrationV2();
  const std::vector<uint8_t> bytes = Encode(ToLcmV2(c, 11, 99, "camera cam1 re-solved"));
  StatusOr<calibration_v2_t> m = DecodeCalibrationV2(bytes.data(), static_cast<int>(bytes.size()));
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->reason, "camera cam1 re-solved");
  EXPECT_EQ(m->calibration_id, 11);
  ASSERT_EQ(m->num_cameras, 3);
  EXPECT_EQ(m->timing[1].shutter, +camera_timing_t::SHUTTER_ROLLING);
  EXPECT_EQ(m->timing[2].estimated, 0);  // NaN in the Calibration: not estimated.
  const Calibration back = FromLcmV2(*m);
  // What calibration_t carries is carried the same.
  const Calibration v1 = FromLcm(ToLcm(c, 11, 99));
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR((back.cameras[i].intrinsics.K() - v1.cameras[i].intrinsics.K()).norm(), 0, 0);
    EXPECT_EQ(back.cameras[i].rms_px, v1.cameras[i].rms_px);
  }
  EXPECT_EQ(back.warnings, v1.warnings);
  EXPECT_EQ(back.cameras[1].camera.shutter, Shutter::kRolling);
  EXPECT_DOUBLE_EQ(back.cameras[1].time_offset_ns, -4125.5);
  EXPECT_DOUBLE_EQ(back.cameras[1].time_offset_stddev_ns, 38.25);
  EXPECT_DOUBLE_EQ(back.cameras[1].line_delay_ns, 14812.0);
  EXPECT_DOUBLE_EQ(back.cameras[1].line_delay_stddev_ns, 9.5);
  EXPECT_DOUBLE_EQ(back.cameras[0].time_offset_ns, 0.0);
  EXPECT_TRUE(std::isnan(back.cameras[2].time_offset_ns));
  ASSERT_EQ(back.suggested_hangings.size(), 1u);
  const SuggestedHanging& h = back.suggested_hangings[0];
  EXPECT_EQ(h.fixed_point_world, Eigen::Vector3d(0.75, -0.5, 2.5));
  EXPECT_DOUBLE_EQ(h.predicted_mean_center_stddev_m, 0.0011);
  EXPECT_DOUBLE_EQ(h.current_max_center_stddev_m, 0.0041);
  EXPECT_EQ(h.cameras_gaining, (std::vector<std::string>{"cam2", "cam0"}));
  // The types stay apart: a calibration_v2_t is no calibration_t and back.
  EXPECT_FALSE(DecodeCalibration(bytes.data(), static_cast<int>(bytes.size())).ok());
  const std::vector<uint8_t> v1_bytes = Encode(ToLcm(c, 11, 99));
  EXPECT_FALSE(DecodeCalibrationV2(v1_bytes.data(), static_cast<int>(v1_bytes.size())).ok());
}

TEST(LcmMessagesTest, StatusV4CarriesTheFaultCountersAndOnlyItsOwnFingerprint) {
  // The daemon's conversion keeps status_v3_t's fields and starts the fault counters at 0.
  status_v3_t v3 = ToStatusV3(SampleStatus());
  v3.refused_replayed = 11;
  v3.control_commands = 2;
  const status_v4_t converted = ToStatusV4(v3);
  EXPECT_EQ(converted.refused_replayed, 11);
  EXPECT_EQ(converted.control_commands, 2);
  EXPECT_EQ(converted.camera_state[1], +status_v4_t::CAMERA_ENDED);
  EXPECT_EQ(converted.reopens, (std::vector<int64_t>{0, 0}));
  EXPECT_EQ(converted.lost_since_utime, (std::vector<int64_t>{0, 0}));
  // A status with every counter set (proto/proto_samples.h) round-trips through the decoder.
  const status_v4_t v4 = proto_samples::StatusV4();
  const std::vector<uint8_t> bytes = Encode(v4);
  auto d = DecodeStatusV4(bytes.data(), static_cast<int>(bytes.size()));
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(d->camera_ids[1], "cam1");
  EXPECT_EQ(d->refused_replayed, 2);
  EXPECT_EQ(d->clock_steps_back, 1);
  EXPECT_EQ(d->clock_stalled, 12);
  EXPECT_EQ(d->lcm_receive_drops, 17);
  EXPECT_EQ(d->reopens[1], 2);
  EXPECT_EQ(d->lost_since_utime[1], 1700000000000000);
  EXPECT_EQ(Encode(*d), bytes);
  // Every truncation is refused; so is the message by every other decoder, and the others'
  // messages by this one.
  for (size_t n = 0; n < bytes.size(); ++n) {
    EXPECT_FALSE(DecodeStatusV4(bytes.data(), static_cast<int>(n)).ok()) << n;
  }
  const int size = static_cast<int>(bytes.size());
  EXPECT_FALSE(DecodeStatus(bytes.data(), size).ok());
  EXPECT_FALSE(DecodeStatusV2(bytes.data(), size).ok());
  EXPECT_FALSE(DecodeStatusV3(bytes.data(), size).ok());
  EXPECT_FALSE(DecodeAnyStatus(bytes.data(), size).ok());
  EXPECT_FALSE(DecodeCalibration(bytes.data(), size).ok());
  EXPECT_FALSE(DecodeBeadObservation(bytes.data(), size).ok());
  EXPECT_FALSE(DecodeCommand(bytes.data(), size).ok());
  for (const auto& other : {Encode(v3), Encode(SampleStatus()), Encode(ToStatusV1(SampleStatus())),
                            Encode(SampleObservation()), Encode(SampleCommand())}) {
    EXPECT_FALSE(DecodeStatusV4(other.data(), static_cast<int>(other.size())).ok());
  }
}

TEST(LcmMessagesTest, EveryTruncationIsRefused) {
  for (const auto& bytes : {Encode(SampleObservation()), Encode(SampleCommand()),
                            Encode(ToLcm(SampleCalibration(), 1, 1)),
                            Encode(ToLcmV2(SampleCalibrationV2(), 1, 1, "solve"))}) {
    for (size_t n = 0; n < bytes.size(); ++n) {
      EXPECT_FALSE(DecodeCalibrationV2(bytes.data(), static_cast<int>(n)).ok());
      EXPECT_FALSE(DecodeBeadObservation(bytes.data(), static_cast<int>(n)).ok());
      EXPECT_FALSE(DecodeCommand(bytes.data(), static_cast<int>(n)).ok());
      EXPECT_FALSE(DecodeCalibration(bytes.data(), static_cast<int>(n)).ok());
      EXPECT_FALSE(DecodeStatus(bytes.data(), static_cast<int>(n)).ok());
      EXPECT_FALSE(DecodeStatusV2(bytes.data(), static_cast<int>(n)).ok());
      EXPECT_FALSE(DecodeAnyStatus(bytes.data(), static_cast<int>(n)).ok());
      EXPECT_FALSE(DecodeStatusV4(bytes.data(), static_cast<int>(n)).ok());
    }
  }
}

TEST(LcmMessagesTest, RandomAndMutatedPacketsNeverCrash) {
  std::mt19937 rng(12345);
  const std::vector<std::vector<uint8_t>> seeds = {
      Encode(SampleObservation()), Encode(SampleCommand()),
      Encode(ToLcm(SampleCalibration(), 1, 1)),
      Encode(ToLcmV2(SampleCalibrationV2(), 1, 1, "solve"))};
  int accepted = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    std::vector<uint8_t> b;
    if (trial % 2 == 0) {
      b.resize(rng() % 400);
      for (auto& x : b) x = static_cast<uint8_t>(rng());
    } else {
      b = seeds[static_cast<size_t>(trial / 2) % seeds.size()];  // Valid fingerprint, mutated.
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int f = 0; f < flips; ++f) b[8 + rng() % (b.size() - 8)] = static_cast<uint8_t>(rng());
    }
    const int n = static_cast<int>(b.size());
    auto o = DecodeBeadObservation(b.data(), n);
    if (o.ok()) {
      ++accepted;
      (void)CheckObservation(*o, 4);  // Must not crash either.
    }
    auto c = DecodeCommand(b.data(), n);
    if (c.ok()) (void)CheckCommand(*c);
    (void)DecodeCalibration(b.data(), n);
    if (auto v2 = DecodeCalibrationV2(b.data(), n); v2.ok()) (void)FromLcmV2(*v2);
    (void)DecodeStatus(b.data(), n);
    (void)DecodeAnyStatus(b.data(), n);
  }
  EXPECT_GT(accepted, 0);  // Mutated payload bytes still decode; the validator judges them.
}

TEST(LcmMessagesTest, LyingLengthFieldsAreRefusedBeforeAllocation) {
  // num_beads = 2^31-1 with a valid fingerprint: lcm-gen's decoder would resize to gigabytes.
  auto b = Encode(SampleObservation());
  const size_t num_beads_at =
      8 + 8 + (4 + 5) + (4 + 7) + 8 + 8 + 4;  // hash utime ids seq ts hanging
  ASSERT_EQ(b[num_beads_at + 3], 4);
  b[num_beads_at] = 0x7f;
  b[num_beads_at + 1] = b[num_beads_at + 2] = b[num_beads_at + 3] = 0xff;
  auto o = DecodeBeadObservation(b.data(), static_cast<int>(b.size()));
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.status().message().find("num_beads"), std::string::npos);
  // A string length of 0 (lcm-gen would assign length -1).
  auto c = Encode(SampleCommand());
  const size_t target_len_at = 8 + 16;
  c[target_len_at] = c[target_len_at + 1] = c[target_len_at + 2] = c[target_len_at + 3] = 0;
  EXPECT_FALSE(DecodeCommand(c.data(), static_cast<int>(c.size())).ok());
  // Negative length.
  c[target_len_at] = 0xff;
  EXPECT_FALSE(DecodeCommand(c.data(), static_cast<int>(c.size())).ok());
  // Another type on the channel.
  const auto cmd = Encode(SampleCommand());
  EXPECT_FALSE(DecodeBeadObservation(cmd.data(), static_cast<int>(cmd.size())).ok());
}

// Found by the lcm_* fuzz targets: a string with a NUL byte before its terminator decoded to a
// message that encodes to other bytes (the encoder stops at the first NUL).
TEST(LcmMessagesTest, StringsWithAnInnerNulAreRefused) {
  bead_observation_t m = SampleObservation();
  m.source = "host-a";
  auto b = Encode(m);
  const size_t source_at = 8 + 8 + (4 + 5) + 4;  // hash utime camera_id, source length
  ASSERT_EQ(std::string(reinterpret_cast<const char*>(&b[source_at]), 6), "host-a");
  ASSERT_TRUE(DecodeBeadObservation(b.data(), static_cast<int>(b.size())).ok());
  b[source_at + 4] = 0;  // "host\0a\0"
  auto o = DecodeBeadObservation(b.data(), static_cast<int>(b.size()));
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.status().message().find("source has a NUL byte inside"), std::string::npos)
      << o.status().message();
  auto c = Encode(SampleCommand());
  const size_t target_at = 8 + 16 + 4;  // "plumbd"
  c[target_at] = 0;
  EXPECT_FALSE(DecodeCommand(c.data(), static_cast<int>(c.size())).ok());
  // A warning "a\0b" (lcm-gen's encoder cannot write it: the bytes are made by hand), in place
  // of the sample's empty warning list at the end of the message.
  const std::vector<uint8_t> ok = Encode(ToLcm(SampleCalibration(), 1, 1));
  std::vector<uint8_t> with_warning(ok.begin(), ok.end() - 4);
  for (int x : {0, 0, 0, 1, 0, 0, 0, 4, int{'a'}, 0, int{'b'}, 0}) {
    with_warning.push_back(static_cast<uint8_t>(x));
  }
  EXPECT_FALSE(DecodeCalibration(with_warning.data(), static_cast<int>(with_warning.size())).ok());
  with_warning[with_warning.size() - 3] = 'x';  // "axb": accepted.
  EXPECT_TRUE(DecodeCalibration(with_warning.data(), static_cast<int>(with_warning.size())).ok());
}

// Found by the lcm_calibration fuzz target: utime * 1000 overflowed int64 (undefined behaviour).
TEST(LcmMessagesTest, CalibrationTimeOutOfRangeIsUnknown) {
  calibration_t m = ToLcm(SampleCalibration(), 1, 1700000000123456);
  EXPECT_EQ(FromLcm(m).created_unix_ns, 1700000000123456000);
  for (int64_t utime : {int64_t{1} << 54, std::numeric_limits<int64_t>::max(),
                        std::numeric_limits<int64_t>::min(), -(int64_t{1} << 54)}) {
    m.utime = utime;
    EXPECT_EQ(FromLcm(m).created_unix_ns, 0) << utime;
  }
}

TEST(LcmMessagesTest, FieldValidation) {
  auto m = SampleObservation();
  EXPECT_FALSE(CheckObservation(m, 3).ok());  // Bead index 3 of a 3-bead string.
  m = SampleObservation();
  m.u[1] = std::nan("");
  EXPECT_FALSE(CheckObservation(m, 4).ok());
  m = SampleObservation();
  m.bead_index[2] = 1;
  EXPECT_FALSE(CheckObservation(m, 4).ok());
  m = SampleObservation();
  m.timestamp_ns = 0;
  EXPECT_FALSE(CheckObservation(m, 4).ok());
  m = SampleObservation();
  m.quality[0] = 2.0f;
  EXPECT_FALSE(CheckObservation(m, 4).ok());
  m = SampleObservation();
  m.camera_id = "cam\n3";
  EXPECT_FALSE(CheckObservation(m, 4).ok());
  m = SampleObservation();
  m.hanging = -1;
  EXPECT_FALSE(CheckObservation(m, 4).ok());

  command_t c = SampleCommand();
  c.command = 42;
  const Status s = CheckCommand(c);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("unknown command 42"), std::string::npos);
  c = SampleCommand();
  c.argument = std::string("a\x01", 2);
  EXPECT_FALSE(CheckCommand(c).ok());

  EXPECT_EQ(ParseCommandName("solve"), +command_t::SOLVE);
  EXPECT_EQ(ParseCommandName("explode"), -1);
  EXPECT_STREQ(CommandName(command_t::RESET), "reset");
}

}  // namespace
}  // namespace plumb::plumbd
