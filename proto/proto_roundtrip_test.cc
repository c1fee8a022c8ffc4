// SPDX-License-Identifier: Apache-2.0
// Every LCM type encodes and decodes to the same values in C++, and rejects truncated bytes.
#include <gtest/gtest.h>

#include "proto_samples.h"

namespace plumb {
namespace {

namespace s = proto_samples;

template <typename T>
T RoundTrip(const T& msg) {
  const std::vector<uint8_t> bytes = s::Encode(msg);
  T out;
  EXPECT_EQ(out.decode(bytes.data(), 0, static_cast<int>(bytes.size())),
            static_cast<int>(bytes.size()));
  return out;
}

template <typename T>
void ExpectTruncationRejected(const T& msg) {
  const std::vector<uint8_t> bytes = s::Encode(msg);
  for (size_t n : {size_t{0}, size_t{3}, size_t{8}, bytes.size() / 2, bytes.size() - 1}) {
    T out;
    EXPECT_LT(out.decode(bytes.data(), 0, static_cast<int>(n)), 0) << "length " << n;
  }
}

TEST(Proto, CalibrationRoundTrip) {
  const calibration_t in = s::Calibration();
  const calibration_t out = RoundTrip(in);
  EXPECT_EQ(out.calibration_id, 42);
  EXPECT_EQ(out.world_frame, in.world_frame);
  ASSERT_EQ(out.num_cameras, 3);
  ASSERT_EQ(out.intrinsics.size(), 3u);
  EXPECT_EQ(out.intrinsics[2].camera_id, "cam2");
  EXPECT_DOUBLE_EQ(out.intrinsics[2].K[0], 1002.0);
  EXPECT_EQ(out.intrinsics[1].distortion, in.intrinsics[1].distortion);
  EXPECT_DOUBLE_EQ(out.poses[1].t_cam_from_world[0], 0.1);
  EXPECT_DOUBLE_EQ(out.poses[1].covariance[7], 2e-6);
  EXPECT_EQ(out.fixed_points_world, in.fixed_points_world);
  EXPECT_EQ(out.warnings, in.warnings);
  EXPECT_EQ(out.status, int8_t{calibration_t::STATUS_WARNINGS});
  ExpectTruncationRejected(in);
}

TEST(Proto, BeadObservationRoundTrip) {
  const bead_observation_t in = s::BeadObservation();
  const bead_observation_t out = RoundTrip(in);
  EXPECT_EQ(out.camera_id, "cam7");
  EXPECT_EQ(out.frame_sequence, 123456789);
  EXPECT_EQ(out.timestamp_ns, 1700000000000777001);
  EXPECT_EQ(out.bead_index, in.bead_index);
  EXPECT_EQ(out.u, in.u);
  EXPECT_EQ(out.v, in.v);
  EXPECT_EQ(out.sigma_px, in.sigma_px);
  ExpectTruncationRejected(in);
}

TEST(Proto, StatusRoundTrip) {
  const status_t in = s::Status();
  const status_t out = RoundTrip(in);
  EXPECT_EQ(out.state, int8_t{status_t::STATE_COLLECTING});
  EXPECT_EQ(out.camera_ids, in.camera_ids);
  EXPECT_EQ(out.drops, in.drops);
  EXPECT_EQ(out.coverage, in.coverage);
  ExpectTruncationRejected(in);
}

TEST(Proto, StatusV2RoundTrip) {
  const status_v2_t in = s::StatusV2();
  const status_v2_t out = RoundTrip(in);
  EXPECT_EQ(out.state, int8_t{status_v2_t::STATE_COLLECTING});
  EXPECT_EQ(out.camera_ids, in.camera_ids);
  EXPECT_EQ(out.drops, in.drops);
  EXPECT_EQ(out.incomplete, in.incomplete);
  EXPECT_EQ(out.frame_rate_hz, in.frame_rate_hz);
  EXPECT_EQ(out.camera_state, in.camera_state);
  ExpectTruncationRejected(in);
  // The two layouts have different fingerprints: neither decodes as the other.
  const std::vector<uint8_t> v2 = s::Encode(in);
  status_t v1;
  EXPECT_LT(v1.decode(v2.data(), 0, static_cast<int>(v2.size())), 0);
  const std::vector<uint8_t> v1_bytes = s::Encode(s::Status());
  status_v2_t not_v2;
  EXPECT_LT(not_v2.decode(v1_bytes.data(), 0, static_cast<int>(v1_bytes.size())), 0);
}

TEST(Proto, CommandRoundTrip) {
  const command_t in = s::Command();
  const command_t out = RoundTrip(in);
  EXPECT_EQ(out.command, int8_t{command_t::SOLVE});
  EXPECT_EQ(out.request_id, 77);
  ExpectTruncationRejected(in);
}

TEST(Proto, WrongTypeIsRejectedByFingerprint) {
  const std::vector<uint8_t> bytes = s::Encode(s::Command());
  status_t out;
  EXPECT_LT(out.decode(bytes.data(), 0, static_cast<int>(bytes.size())), 0);
}

}  // namespace
}  // namespace plumb
