// SPDX-License-Identifier: Apache-2.0
// The boundary between LCM and plumb's types: safe decoding of untrusted packets (a structural
// walk of the wire format before lcm-gen's decoder, which trusts length fields), field
// validation, and conversion between the LCM messages and the solver's types.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "plumb/bead_observation_t.hpp"
#include "plumb/calibration_t.hpp"
#include "plumb/calibration_v2_t.hpp"
#include "plumb/command_t.hpp"
#include "plumb/signed_message_t.hpp"
#include "plumb/status_t.hpp"
#include "plumb/status_v2_t.hpp"
#include "plumb/status_v3_t.hpp"
#include "plumb/status_v4_t.hpp"
#include "solver/calibration.h"
#include "solver/observation.h"
#include "solver/status.h"

namespace plumb::plumbd {

// Limits of what a valid message may hold; anything larger is refused before allocation.
constexpr int kMaxBeadsPerObservation = 1024;
constexpr int kMaxIdLength = 128;
constexpr int kMaxCamerasPerMessage = 4096;
constexpr int kMaxTextLength = 4096;
constexpr int kMaxSignedPayload = 65536;  // A bead_observation_t of 1024 beads is ~27 KB.
constexpr int kMaxKeyIdLength = 64;

// Decodes bytes received on an LCM channel. kInvalidArgument (saying what is wrong: size,
// fingerprint, a length field) for truncated, random or foreign packets; never throws, never
// allocates more than the packet justifies.
StatusOr<bead_observation_t> DecodeBeadObservation(const void* data, int size);
StatusOr<command_t> DecodeCommand(const void* data, int size);
StatusOr<status_t> DecodeStatus(const void* data, int size);
StatusOr<status_v2_t> DecodeStatusV2(const void* data, int size);
StatusOr<status_v3_t> DecodeStatusV3(const void* data, int size);
StatusOr<status_v4_t> DecodeStatusV4(const void* data, int size);
StatusOr<calibration_t> DecodeCalibration(const void* data, int size);
StatusOr<calibration_v2_t> DecodeCalibrationV2(const void* data, int size);
// The envelope only; daemon/signed_message.h verifies it.
StatusOr<signed_message_t> DecodeSignedMessage(const void* data, int size);

// A status as another plumbd publishes it: a status_v2_t, or status_t (release 1's layout, all
// a release-1 host sends). `extended` is false for a status_t: its incomplete, frame_rate_hz and
// camera_state are then not known (0, 0, CAMERA_UNKNOWN), not reported as such.
struct ReceivedStatus {
  status_v2_t status;
  bool extended = false;
};
// Decodes either by its fingerprint; errors as the decoders above.
StatusOr<ReceivedStatus> DecodeAnyStatus(const void* data, int size);

// The channel of version `version` of the messages of `channel` (proto/README.md): `channel`
// itself for version 1, `channel`_V<version> after it (PLUMB_STATUS_V2 for status_v2_t).
std::string VersionedChannel(const std::string& channel, int version);

// The legacy publication on a status channel, for the clients of release 1: `s` in release 1's
// layout (status_t), with a warning that says where the current type is. Encoded.
std::vector<uint8_t> LegacyStatusMessage(const status_v2_t& s, const std::string& channel);
// Release 1's layout of a status: the fields status_t has.
status_t ToStatusV1(const status_v2_t& s);
// Release 3's layout: `s` with the refused-message counters at 0 (the daemon fills them).
status_v3_t ToStatusV3(const status_v2_t& s);
// The current layout: `s` with the fault counters at 0 and every camera running (the daemon
// fills them).
status_v4_t ToStatusV4(const status_v3_t& s);

// Encodes any lcm-gen message into bytes (for logs and tests).
template <typename Message>
std::vector<uint8_t> Encode(const Message& m) {
  std::vector<uint8_t> bytes(static_cast<size_t>(m.getEncodedSize()));
  m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

// The fields of a decoded observation: camera id printable and short, timestamp positive,
// num_beads within limits, every coordinate finite, sigma >= 0, quality in [0, 1], no bead index
// twice, indices in [0, num_string_beads) when num_string_beads > 0.
Status CheckObservation(const bead_observation_t& m, int num_string_beads);
// A command in [START, STATUS], printable target and argument.
Status CheckCommand(const command_t& m);
const char* CommandName(int8_t command);  // "start", ..., or "unknown".
// Parses "start", "stop", "solve", "reset", "status"; -1 when unknown.
int8_t ParseCommandName(const std::string& name);
const char* StateName(int8_t state);  // "idle", "collecting", ...

BeadObservation ToBeadObservation(const bead_observation_t& m);
bead_observation_t ToLcm(const BeadObservation& o, const std::string& source, int hanging,
                         int64_t utime);

// The calibration as published: K row-major, distortion in OpenCV order (model "opencv"),
// poses as quaternions w x y z, status OK / WARNINGS / FAILED from success and warnings.
calibration_t ToLcm(const Calibration& c, int64_t calibration_id, int64_t utime);
// The inverse (for subscribers written in C++ and for tests); standard deviations included.
Calibration FromLcm(const calibration_t& m);
// Release 2 (PLUMB_CALIBRATION_V2): the same, plus each camera's time offset and line delay
// (NaN and `estimated` 0 when the solve did not estimate them), the suggested hangings and
// `reason`, why this calibration was made ("solve", a camera re-solved after a bump, ...).
calibration_v2_t ToLcmV2(const Calibration& c, int64_t calibration_id, int64_t utime,
                         const std::string& reason);
Calibration FromLcmV2(const calibration_v2_t& m);

int64_t NowMicros();  // CLOCK_REALTIME, microseconds since the epoch.

}  // namespace plumb::plumbd
