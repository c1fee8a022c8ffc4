// SPDX-License-Identifier: Apache-2.0
// Safe decoding, validation and conversion of plumb's LCM messages.
#include "daemon/lcm_messages.h"

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>

namespace plumb::plumbd {
namespace {

// Walks the LCM wire format (big-endian, strings as int32 length including the NUL, then the
// bytes) and checks every length field against the bytes that remain, so that lcm-gen's decoder
// (which resizes vectors to the length it reads) only ever sees consistent packets.
class WireWalker {
 public:
  WireWalker(const void* data, int size) : p_(static_cast<const uint8_t*>(data)), size_(size) {}

  bool Skip(int64_t bytes) {
    if (!ok_ || bytes < 0 || bytes > size_ - pos_) return Fail("truncated");
    pos_ += bytes;
    return true;
  }
  bool Int32(int32_t* v) {
    if (!ok_ || size_ - pos_ < 4) return Fail("truncated");
    uint32_t u = 0;
    for (int i = 0; i < 4; ++i) u = (u << 8) | p_[pos_ + i];
    *v = static_cast<int32_t>(u);
    pos_ += 4;
    return true;
  }
  bool Int64(int64_t* v) {
    if (!ok_ || size_ - pos_ < 8) return Fail("truncated");
    uint64_t u = 0;
    for (int i = 0; i < 8; ++i) u = (u << 8) | p_[pos_ + i];
    *v = static_cast<int64_t>(u);
    pos_ += 8;
    return true;
  }
  // A count field in [0, max].
  bool Count(int32_t max, int32_t* n, const char* what) {
    if (!Int32(n)) return false;
    if (*n < 0 || *n > max) return Fail(std::string(what) + " = " + std::to_string(*n));
    return true;
  }
  bool String(int max_length, const char* what) {
    int32_t len = 0;
    if (!Int32(&len)) return false;
    if (len < 1 || len - 1 > max_length || len > size_ - pos_) {
      return Fail(std::string("string ") + what + " has length field " + std::to_string(len));
    }
    if (p_[pos_ + len - 1] != 0) return Fail(std::string("string ") + what + " not terminated");
    // lcm-gen's decoder keeps bytes after an inner NUL, its encoder stops at the first one: such
    // a string would be logged or relayed as another message than the one received.
    if (std::memchr(p_ + pos_, 0, static_cast<size_t>(len - 1)) != nullptr) {
      return Fail(std::string("string ") + what + " has a NUL byte inside");
    }
    pos_ += len;
    return true;
  }
  bool Hash(int64_t expected) {
    int64_t h = 0;
    if (!Int64(&h)) return false;
    if (h != expected) return Fail("fingerprint does not match (another type, or garbage)");
    return true;
  }
  bool AtEnd() {
    if (ok_ && pos_ != size_) return Fail(std::to_string(size_ - pos_) + " trailing bytes");
    return ok_;
  }
  const std::string& error() const { return error_; }
  bool ok() const { return ok_; }

 private:
  bool Fail(const std::string& why) {
    if (ok_) error_ = why;
    ok_ = false;
    return false;
  }
  const uint8_t* p_;
  int64_t size_;
  int64_t pos_ = 0;
  bool ok_ = true;
  std::string error_;
};

template <typename Message>
StatusOr<Message> FinishDecode(WireWalker& w, const void* data, int size) {
  if (!w.AtEnd()) {
    return InvalidArgument(std::string(Message::getTypeName()) + ": " + w.error() + " (" +
                           std::to_string(size) + " bytes)");
  }
  Message m;
  try {
    if (m.decode(data, 0, size) != size) {
      return InvalidArgument(std::string(Message::getTypeName()) + ": decoder refused it");
    }
  } catch (const std::exception& e) {
    return InvalidArgument(std::string(Message::getTypeName()) + ": " + e.what());
  }
  return m;
}

bool Printable(const std::string& s) {
  for (unsigned char c : s) {
    if (c < 0x20 || c == 0x7f) return false;
  }
  return true;
}

// The fields status_t and status_v2_t share (all of status_t); returns num_cameras, or -1.
int32_t WalkStatusV1Fields(WireWalker& w, int64_t fingerprint) {
  int32_t n = 0;
  if (!(w.Hash(fingerprint) && w.Skip(8) && w.String(kMaxIdLength, "source") && w.Skip(1) &&
        w.String(kMaxTextLength, "message") && w.Skip(4 + 8 + 8 + 8) &&
        w.Count(kMaxCamerasPerMessage, &n, "num_cameras"))) {
    return -1;
  }
  for (int i = 0; i < n && w.String(kMaxIdLength, "camera_ids"); ++i) {
  }
  // frames, drops, observations, coverage; then bad_messages.
  w.Skip(int64_t{n} * (8 + 8 + 8 + 4)) && w.Skip(8);
  int32_t nw = 0;
  if (w.Count(kMaxCamerasPerMessage, &nw, "num_warnings")) {
    for (int i = 0; i < nw && w.String(kMaxTextLength, "warnings"); ++i) {
    }
  }
  return w.ok() ? n : -1;
}

// The fields status_t and status_v2_t share (all of status_t's), copied either way.
template <typename From, typename To>
void CopyStatusV1Fields(const From& from, To* to) {
  to->utime = from.utime;
  to->source = from.source;
  to->state = from.state;
  to->message = from.message;
  to->progress = from.progress;
  to->instants_collected = from.instants_collected;
  to->instants_target = from.instants_target;
  to->last_calibration_id = from.last_calibration_id;
  to->num_cameras = from.num_cameras;
  to->camera_ids = from.camera_ids;
  to->frames = from.frames;
  to->drops = from.drops;
  to->observations = from.observations;
  to->coverage = from.coverage;
  to->bad_messages = from.bad_messages;
  to->num_warnings = from.num_warnings;
  to->warnings = from.warnings;
}

// status_v2_t's fields (status_t's and the capture health), from any later layout or to it.
template <typename From, typename To>
void CopyStatusV2Fields(const From& from, To* to) {
  CopyStatusV1Fields(from, to);
  to->incomplete = from.incomplete;
  to->frame_rate_hz = from.frame_rate_hz;
  to->camera_state = from.camera_state;
}

bool HasFingerprint(const void* data, int size, int64_t fingerprint) {
  WireWalker w(data, size);
  return w.Hash(fingerprint);
}

// The deprecation notice of the legacy status publication (proto/README.md).
std::string LegacyStatusNotice(const std::string& channel) {
  return "deprecated: " + channel +
         " carries release 1's status_t for its clients until a coming release; read "
         "status_v2_t on " +
         VersionedChannel(channel, 2) + " (plumb's proto/README.md)";
}

}  // namespace

StatusOr<bead_observation_t> DecodeBeadObservation(const void* data, int size) {
  WireWalker w(data, size);
  int32_t n = 0;
  w.Hash(bead_observation_t::getHash()) && w.Skip(8) && w.String(kMaxIdLength, "camera_id") &&
      w.String(kMaxIdLength, "source") && w.Skip(8 + 8 + 4) &&
      w.Count(kMaxBeadsPerObservation, &n, "num_beads") && w.Skip(int64_t{n} * (2 + 8 + 8 + 4 + 4));
  return FinishDecode<bead_observation_t>(w, data, size);
}

StatusOr<command_t> DecodeCommand(const void* data, int size) {
  WireWalker w(data, size);
  w.Hash(command_t::getHash()) && w.Skip(16) && w.String(kMaxIdLength, "target") && w.Skip(1) &&
      w.String(kMaxTextLength, "argument");
  return FinishDecode<command_t>(w, data, size);
}

StatusOr<status_t> DecodeStatus(const void* data, int size) {
  WireWalker w(data, size);
  WalkStatusV1Fields(w, status_t::getHash());
  return FinishDecode<status_t>(w, data, size);
}

StatusOr<status_v2_t> DecodeStatusV2(const void* data, int size) {
  WireWalker w(data, size);
  const int32_t n = WalkStatusV1Fields(w, status_v2_t::getHash());
  if (n >= 0) {
    w.Skip(int64_t{n} * (8 + 4 + 1));  // incomplete, frame_rate_hz, camera_state.
  }
  return FinishDecode<status_v2_t>(w, data, size);
}

StatusOr<ReceivedStatus> DecodeAnyStatus(const void* data, int size) {
  ReceivedStatus r;
  if (HasFingerprint(data, size, status_t::getHash())) {
    PLUMB_ASSIGN_OR_RETURN(const status_t old, DecodeStatus(data, size));
    CopyStatusV1Fields(old, &r.status);
    const size_t n = static_cast<size_t>(old.num_cameras);
    r.status.incomplete.assign(n, 0);
    r.status.frame_rate_hz.assign(n, 0.0f);
    r.status.camera_state.assign(n, int8_t{status_v2_t::CAMERA_UNKNOWN});
    r.extended = false;
    return r;
  }
  PLUMB_ASSIGN_OR_RETURN(r.status, DecodeStatusV2(data, size));
  r.extended = true;
  return r;
}

StatusOr<status_v3_t> DecodeStatusV3(const void* data, int size) {
  WireWalker w(data, size);
  const int32_t n = WalkStatusV1Fields(w, status_v3_t::getHash());
  if (n >= 0) {
    w.Skip(int64_t{n} * (8 + 4 + 1)) && w.Skip(7 * 8);  // status_v2_t's, then the counters.
  }
  return FinishDecode<status_v3_t>(w, data, size);
}

StatusOr<status_v4_t> DecodeStatusV4(const void* data, int size) {
  WireWalker w(data, size);
  const int32_t n = WalkStatusV1Fields(w, status_v4_t::getHash());
  if (n >= 0) {
    // status_v2_t's arrays, status_v3_t's counters, the fault counters, reopens and lost_since.
    w.Skip(int64_t{n} * (8 + 4 + 1)) && w.Skip(7 * 8) && w.Skip(6 * 8) && w.Skip(int64_t{n} * 16);
  }
  return FinishDecode<status_v4_t>(w, data, size);
}

StatusOr<signed_message_t> DecodeSignedMessage(const void* data, int size) {
  WireWalker w(data, size);
  int32_t n = 0;
  w.Hash(signed_message_t::getHash()) && w.Skip(8) && w.String(kMaxKeyIdLength, "key_id") &&
      w.Skip(8 + 16) && w.Count(kMaxSignedPayload, &n, "payload_size") && w.Skip(n) && w.Skip(32);
  return FinishDecode<signed_message_t>(w, data, size);
}

status_v3_t ToStatusV3(const status_v2_t& s) {
  status_v3_t v3{};
  CopyStatusV2Fields(s, &v3);
  return v3;
}

status_v4_t ToStatusV4(const status_v3_t& s) {
  status_v4_t v4{};
  CopyStatusV2Fields(s, &v4);
  v4.refused_unsigned = s.refused_unsigned;
  v4.refused_bad_signature = s.refused_bad_signature;
  v4.refused_wrong_key = s.refused_wrong_key;
  v4.refused_replayed = s.refused_replayed;
  v4.refused_stale = s.refused_stale;
  v4.refused_malformed = s.refused_malformed;
  v4.control_commands = s.control_commands;
  const size_t n = static_cast<size_t>(s.num_cameras);
  v4.reopens.assign(n, 0);
  v4.lost_since_utime.assign(n, 0);
  return v4;
}

status_t ToStatusV1(const status_v2_t& s) {
  status_t old;
  CopyStatusV1Fields(s, &old);
  return old;
}

std::string VersionedChannel(const std::string& channel, int version) {
  return version <= 1 ? channel : channel + "_V" + std::to_string(version);
}

std::vector<uint8_t> LegacyStatusMessage(const status_v2_t& s, const std::string& channel) {
  status_t legacy = ToStatusV1(s);
  legacy.warnings.push_back(LegacyStatusNotice(channel));
  legacy.num_warnings = static_cast<int32_t>(legacy.warnings.size());
  return Encode(legacy);
}

namespace {

// The camera_intrinsics_t and camera_pose_t arrays of a calibration, `nc` of each.
bool WalkCameras(WireWalker& w, int32_t nc) {
  for (int i = 0; i < nc && w.ok(); ++i) {  // camera_intrinsics_t
    int32_t nd = 0;
    w.Skip(8) && w.String(kMaxIdLength, "camera_id") && w.Skip(4 + 4 + 9 * 8 + 5 * 8) &&
        w.String(kMaxIdLength, "distortion_model") && w.Count(64, &nd, "num_distortion") &&
        w.Skip(int64_t{nd} * 16);
  }
  for (int i = 0; i < nc && w.ok(); ++i) {  // camera_pose_t
    w.Skip(8) && w.String(kMaxIdLength, "camera_id") && w.Skip((4 + 3 + 36) * 8);
  }
  return w.ok();
}

// From rms_px to the end of the warnings (the same in both versions of the calibration).
bool WalkFigures(WireWalker& w, int32_t nc) {
  int32_t nw = 0;
  if (w.Skip(int64_t{nc} * 8 + 3 * 8 + 4 + 4 + 1) &&
      w.Count(kMaxCamerasPerMessage, &nw, "num_warnings")) {
    for (int i = 0; i < nw && w.String(kMaxTextLength, "warnings"); ++i) {
    }
  }
  return w.ok();
}

}  // namespace

StatusOr<calibration_t> DecodeCalibration(const void* data, int size) {
  WireWalker w(data, size);
  int32_t nf = 0, nc = 0;
  if (w.Hash(calibration_t::getHash()) && w.Skip(16) && w.String(kMaxTextLength, "world_frame") &&
      w.Count(kMaxCamerasPerMessage, &nf, "num_fixed_points") && w.Skip(int64_t{nf} * 24) &&
      w.Count(kMaxCamerasPerMessage, &nc, "num_cameras") && WalkCameras(w, nc)) {
    WalkFigures(w, nc);
  }
  return FinishDecode<calibration_t>(w, data, size);
}

StatusOr<calibration_v2_t> DecodeCalibrationV2(const void* data, int size) {
  WireWalker w(data, size);
  int32_t nf = 0, nc = 0, ns = 0;
  if (w.Hash(calibration_v2_t::getHash()) && w.Skip(16) && w.String(kMaxTextLength, "reason") &&
      w.String(kMaxTextLength, "world_frame") &&
      w.Count(kMaxCamerasPerMessage, &nf, "num_fixed_points") && w.Skip(int64_t{nf} * 24) &&
      w.Count(kMaxCamerasPerMessage, &nc, "num_cameras") && WalkCameras(w, nc)) {
    for (int i = 0; i < nc && w.ok(); ++i) {  // camera_timing_t
      w.String(kMaxIdLength, "camera_id") && w.Skip(1 + 1 + 4 * 8);
    }
    if (WalkFigures(w, nc) && w.Count(kMaxCamerasPerMessage, &ns, "num_suggested_hangings")) {
      for (int i = 0; i < ns && w.ok(); ++i) {  // suggested_hanging_t
        int32_t ng = 0;
        if (w.Skip((3 + 4) * 8) && w.Count(kMaxCamerasPerMessage, &ng, "num_cameras_gaining")) {
          for (int k = 0; k < ng && w.String(kMaxIdLength, "cameras_gaining"); ++k) {
          }
        }
      }
    }
  }
  return FinishDecode<calibration_v2_t>(w, data, size);
}

Status CheckObservation(const bead_observation_t& m, int num_string_beads) {
  const std::string who = "observation of camera '" + m.camera_id + "'";
  if (m.camera_id.empty() || !Printable(m.camera_id)) {
    return InvalidArgument("observation with an empty or unprintable camera_id");
  }
  if (!Printable(m.source)) return InvalidArgument(who + ": unprintable source");
  if (m.timestamp_ns <= 0) return InvalidArgument(who + ": timestamp_ns must be > 0");
  if (m.frame_sequence < 0) return InvalidArgument(who + ": frame_sequence must be >= 0");
  if (m.hanging < 0 || m.hanging > 1000) {
    return InvalidArgument(who + ": hanging " + std::to_string(m.hanging) + " out of [0, 1000]");
  }
  if (m.num_beads < 0 || m.num_beads > kMaxBeadsPerObservation) {
    return InvalidArgument(who + ": num_beads " + std::to_string(m.num_beads));
  }
  std::set<int> seen;
  for (int i = 0; i < m.num_beads; ++i) {
    const int b = m.bead_index[i];
    if (b < 0 || (num_string_beads > 0 && b >= num_string_beads)) {
      return InvalidArgument(who + ": bead index " + std::to_string(b) + " not in [0, " +
                             std::to_string(num_string_beads) + ")");
    }
    if (!seen.insert(b).second) {
      return InvalidArgument(who + ": bead index " + std::to_string(b) + " twice");
    }
    if (!std::isfinite(m.u[i]) || !std::isfinite(m.v[i]) || std::abs(m.u[i]) > 1e6 ||
        std::abs(m.v[i]) > 1e6) {
      return InvalidArgument(who + ": bead " + std::to_string(b) + " has a non-finite position");
    }
    if (!std::isfinite(m.sigma_px[i]) || m.sigma_px[i] < 0) {
      return InvalidArgument(who + ": bead " + std::to_string(b) + " has an invalid sigma_px");
    }
    if (!(m.quality[i] >= 0.0f && m.quality[i] <= 1.0f)) {
      return InvalidArgument(who + ": bead " + std::to_string(b) + " has quality outside [0, 1]");
    }
  }
  return Status::Ok();
}

const char* CommandName(int8_t command) {
  switch (command) {
    case command_t::START:
      return "start";
    case command_t::STOP:
      return "stop";
    case command_t::SOLVE:
      return "solve";
    case command_t::RESET:
      return "reset";
    case command_t::STATUS:
      return "status";
    default:
      return "unknown";
  }
}

int8_t ParseCommandName(const std::string& name) {
  for (int8_t c = command_t::START; c <= command_t::STATUS; ++c) {
    if (name == CommandName(c)) return c;
  }
  return -1;
}

const char* StateName(int8_t state) {
  switch (state) {
    case status_t::STATE_IDLE:
      return "idle";
    case status_t::STATE_COLLECTING:
      return "collecting";
    case status_t::STATE_SOLVING:
      return "solving";
    case status_t::STATE_PUBLISHING:
      return "publishing";
    case status_t::STATE_ERROR:
      return "error";
    default:
      return "unknown";
  }
}

Status CheckCommand(const command_t& m) {
  if (m.command < command_t::START || m.command > command_t::STATUS) {
    return InvalidArgument("unknown command " + std::to_string(int{m.command}) + " (request_id " +
                           std::to_string(m.request_id) + ")");
  }
  if (!Printable(m.target)) return InvalidArgument("command with an unprintable target");
  if (!Printable(m.argument)) return InvalidArgument("command with an unprintable argument");
  return Status::Ok();
}

BeadObservation ToBeadObservation(const bead_observation_t& m) {
  BeadObservation o;
  o.camera_id = m.camera_id;
  o.frame_sequence = static_cast<uint64_t>(m.frame_sequence);
  o.timestamp_ns = m.timestamp_ns;
  o.beads.resize(static_cast<size_t>(m.num_beads));
  for (int i = 0; i < m.num_beads; ++i) {
    DetectedBead& b = o.beads[static_cast<size_t>(i)];
    b.bead = m.bead_index[i];
    b.uv = Eigen::Vector2d(m.u[i], m.v[i]);
    b.sigma_px = m.sigma_px[i];
    b.quality = m.quality[i];
  }
  return o;
}

bead_observation_t ToLcm(const BeadObservation& o, const std::string& source, int hanging,
                         int64_t utime) {
  bead_observation_t m;
  m.utime = utime;
  m.camera_id = o.camera_id;
  m.source = source;
  m.frame_sequence = static_cast<int64_t>(o.frame_sequence);
  m.timestamp_ns = o.timestamp_ns;
  m.hanging = hanging;
  for (const DetectedBead& b : o.beads) {
    if (b.bead < 0) continue;  // Unidentified blobs are not published.
    m.bead_index.push_back(static_cast<int16_t>(b.bead));
    m.u.push_back(b.uv.x());
    m.v.push_back(b.uv.y());
    m.sigma_px.push_back(static_cast<float>(b.sigma_px));
    m.quality.push_back(b.quality);
  }
  m.num_beads = static_cast<int32_t>(m.bead_index.size());
  return m;
}

namespace {

// The fields calibration_t and calibration_v2_t share, from `c`.
template <typename Message>
void FillCalibration(const Calibration& c, int64_t calibration_id, int64_t utime, Message* out) {
  Message& m = *out;
  m.utime = utime;
  m.calibration_id = calibration_id;
  m.world_frame = c.world_frame;
  m.num_fixed_points = static_cast<int32_t>(c.fixed_points_world.size());
  for (const Eigen::Vector3d& p : c.fixed_points_world) {
    m.fixed_points_world.push_back({p.x(), p.y(), p.z()});
  }
  m.num_cameras = static_cast<int32_t>(c.cameras.size());
  for (const CameraCalibration& cc : c.cameras) {
    camera_intrinsics_t in;
    in.utime = utime;
    in.camera_id = cc.camera.id;
    in.width = cc.camera.width;
    in.height = cc.camera.height;
    const Eigen::Matrix3d K = cc.intrinsics.K();
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) in.K[3 * r + k] = K(r, k);
    }
    for (int k = 0; k < kNumIntrinsicParams; ++k) in.K_stddev[k] = cc.intrinsics_stddev[k];
    in.distortion_model = "opencv";
    in.num_distortion = kNumDistortionParams;
    in.distortion.assign(cc.intrinsics.dist.begin(), cc.intrinsics.dist.end());
    in.distortion_stddev.assign(cc.distortion_stddev.begin(), cc.distortion_stddev.end());
    m.intrinsics.push_back(in);

    camera_pose_t pose;
    pose.utime = utime;
    pose.camera_id = cc.camera.id;
    const Eigen::Quaterniond q = cc.cam_from_world.rotation.normalized();
    pose.q_cam_from_world[0] = q.w();
    pose.q_cam_from_world[1] = q.x();
    pose.q_cam_from_world[2] = q.y();
    pose.q_cam_from_world[3] = q.z();
    for (int k = 0; k < 3; ++k) pose.t_cam_from_world[k] = cc.cam_from_world.translation[k];
    for (int r = 0; r < 6; ++r) {
      for (int k = 0; k < 6; ++k) pose.covariance[6 * r + k] = cc.pose_covariance(r, k);
    }
    m.poses.push_back(pose);
    m.rms_px.push_back(cc.rms_px);
  }
  m.rms_px_overall = c.rms_px;
  m.bead_spacing_error_pct = c.bead_spacing_error_pct;
  m.bead_spacing_error_mm = c.bead_spacing_error_mm;
  m.num_instants = c.num_instants;
  m.num_observations = c.num_observations;
  std::vector<std::string> warnings;
  if (!c.success) warnings.push_back(c.message.empty() ? "calibration failed" : c.message);
  for (const std::string& w : c.warnings) warnings.push_back(w);
  for (const CameraCalibration& cc : c.cameras) {
    for (const std::string& w : cc.warnings) warnings.push_back(cc.camera.id + ": " + w);
  }
  m.status = !c.success         ? Message::STATUS_FAILED
             : warnings.empty() ? Message::STATUS_OK
                                : Message::STATUS_WARNINGS;
  m.num_warnings = static_cast<int32_t>(warnings.size());
  m.warnings = warnings;
}

// The fields calibration_t and calibration_v2_t share, into a Calibration.
template <typename Message>
Calibration ReadCalibration(const Message& m) {
  Calibration c;
  // A utime beyond int64 nanoseconds (a corrupt or hostile packet) is no time: 0, unknown.
  constexpr int64_t kMaxMicros = std::numeric_limits<int64_t>::max() / 1000;
  c.created_unix_ns = m.utime >= -kMaxMicros && m.utime <= kMaxMicros ? m.utime * 1000 : 0;
  c.calibration_id = std::to_string(m.calibration_id);
  c.world_frame = m.world_frame;
  for (const auto& p : m.fixed_points_world) c.fixed_points_world.emplace_back(p[0], p[1], p[2]);
  for (int i = 0; i < m.num_cameras; ++i) {
    const camera_intrinsics_t& in = m.intrinsics[static_cast<size_t>(i)];
    const camera_pose_t& pose = m.poses[static_cast<size_t>(i)];
    CameraCalibration cc;
    cc.camera.id = in.camera_id;
    cc.camera.width = in.width;
    cc.camera.height = in.height;
    Eigen::Matrix3d K;
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) K(r, k) = in.K[3 * r + k];
    }
    std::array<double, kNumDistortionParams> dist{};
    for (int k = 0; k < std::min(in.num_distortion, kNumDistortionParams); ++k) {
      dist[static_cast<size_t>(k)] = in.distortion[static_cast<size_t>(k)];
      cc.distortion_stddev[static_cast<size_t>(k)] = in.distortion_stddev[static_cast<size_t>(k)];
    }
    cc.intrinsics = CameraIntrinsics::FromK(K, dist);
    for (int k = 0; k < kNumIntrinsicParams; ++k) cc.intrinsics_stddev[k] = in.K_stddev[k];
    cc.cam_from_world.rotation =
        Eigen::Quaterniond(pose.q_cam_from_world[0], pose.q_cam_from_world[1],
                           pose.q_cam_from_world[2], pose.q_cam_from_world[3]);
    cc.cam_from_world.translation = Eigen::Vector3d(
        pose.t_cam_from_world[0], pose.t_cam_from_world[1], pose.t_cam_from_world[2]);
    for (int r = 0; r < 6; ++r) {
      for (int k = 0; k < 6; ++k) cc.pose_covariance(r, k) = pose.covariance[6 * r + k];
    }
    cc.rms_px = m.rms_px[static_cast<size_t>(i)];
    cc.calibrated = m.status != Message::STATUS_FAILED;
    c.cameras.push_back(cc);
  }
  c.rms_px = m.rms_px_overall;
  c.bead_spacing_error_pct = m.bead_spacing_error_pct;
  c.bead_spacing_error_mm = m.bead_spacing_error_mm;
  c.num_instants = m.num_instants;
  c.num_observations = m.num_observations;
  c.success = m.status != Message::STATUS_FAILED;
  c.warnings = m.warnings;
  if (!c.success && !c.warnings.empty()) c.message = c.warnings.front();
  return c;
}

}  // namespace

calibration_t ToLcm(const Calibration& c, int64_t calibration_id, int64_t utime) {
  calibration_t m;
  FillCalibration(c, calibration_id, utime, &m);
  return m;
}

Calibration FromLcm(const calibration_t& m) { return ReadCalibration(m); }

calibration_v2_t ToLcmV2(const Calibration& c, int64_t calibration_id, int64_t utime,
                         const std::string& reason) {
  calibration_v2_t m;
  FillCalibration(c, calibration_id, utime, &m);
  m.reason = reason;
  for (const CameraCalibration& cc : c.cameras) {
    camera_timing_t t;
    t.camera_id = cc.camera.id;
    t.shutter = cc.camera.shutter == Shutter::kRolling ? camera_timing_t::SHUTTER_ROLLING
                                                       : camera_timing_t::SHUTTER_GLOBAL;
    t.estimated = std::isnan(cc.time_offset_ns) ? 0 : 1;
    t.time_offset_ns = cc.time_offset_ns;
    t.time_offset_stddev_ns = cc.time_offset_stddev_ns;
    t.line_delay_ns = cc.line_delay_ns;
    t.line_delay_stddev_ns = cc.line_delay_stddev_ns;
    m.timing.push_back(t);
  }
  for (const SuggestedHanging& h : c.suggested_hangings) {
    suggested_hanging_t s;
    for (int k = 0; k < 3; ++k) s.fixed_point_world[k] = h.fixed_point_world[k];
    s.predicted_mean_center_stddev_m = h.predicted_mean_center_stddev_m;
    s.predicted_max_center_stddev_m = h.predicted_max_center_stddev_m;
    s.current_mean_center_stddev_m = h.current_mean_center_stddev_m;
    s.current_max_center_stddev_m = h.current_max_center_stddev_m;
    s.num_cameras_gaining = static_cast<int32_t>(h.cameras_gaining.size());
    s.cameras_gaining = h.cameras_gaining;
    m.suggested_hangings.push_back(s);
  }
  m.num_suggested_hangings = static_cast<int32_t>(m.suggested_hangings.size());
  return m;
}

Calibration FromLcmV2(const calibration_v2_t& m) {
  Calibration c = ReadCalibration(m);
  for (size_t i = 0; i < c.cameras.size(); ++i) {
    const camera_timing_t& t = m.timing[i];
    CameraCalibration& cc = c.cameras[i];
    cc.camera.shutter =
        t.shutter == camera_timing_t::SHUTTER_ROLLING ? Shutter::kRolling : Shutter::kGlobal;
    if (t.estimated != 0) {
      cc.time_offset_ns = t.time_offset_ns;
      cc.time_offset_stddev_ns = t.time_offset_stddev_ns;
      cc.line_delay_ns = t.line_delay_ns;
      cc.line_delay_stddev_ns = t.line_delay_stddev_ns;
    }
  }
  for (const suggested_hanging_t& s : m.suggested_hangings) {
    SuggestedHanging h;
    h.fixed_point_world =
        Eigen::Vector3d(s.fixed_point_world[0], s.fixed_point_world[1], s.fixed_point_world[2]);
    h.predicted_mean_center_stddev_m = s.predicted_mean_center_stddev_m;
    h.predicted_max_center_stddev_m = s.predicted_max_center_stddev_m;
    h.current_mean_center_stddev_m = s.current_mean_center_stddev_m;
    h.current_max_center_stddev_m = s.current_max_center_stddev_m;
    h.cameras_gaining = s.cameras_gaining;
    c.suggested_hangings.push_back(h);
  }
  return c;
}

int64_t NowMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace plumb::plumbd
