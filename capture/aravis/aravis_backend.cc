// SPDX-License-Identifier: Apache-2.0
// The Aravis backend: enumeration, opening, GenICam configuration, the GVSP stream and its
// buffer pool, timestamps and drop accounting.
#include "capture/aravis/aravis_backend.h"

#include <arpa/inet.h>
#include <arv.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <sstream>
#include <thread>

#include "capture/device_clock.h"
#include "capture/frame_accounting.h"
#include "solver/io/text_file.h"
#include "solver/io/yaml_options.h"
#include "solver/logging.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "capture.aravis";
constexpr uint16_t kGvcpPort = 3956;

// Aravis keeps process-wide interface lists; enumeration and opening are serialized.
std::mutex& AravisSystemMutex() {
  static std::mutex* m = new std::mutex();
  return *m;
}

std::string TakeError(GError** error) {
  std::string m = (*error != nullptr && (*error)->message != nullptr) ? (*error)->message
                                                                      : "unknown Aravis error";
  g_clear_error(error);
  return m;
}

std::string Join(const std::vector<std::string>& v) {
  return v.empty() ? "none" : io::Join(v, ", ");
}

struct PixelMapping {
  PixelFormat plumb;
  ArvPixelFormat arv;
};
constexpr PixelMapping kPixelMappings[] = {
    {PixelFormat::kMono8, ARV_PIXEL_FORMAT_MONO_8},
    {PixelFormat::kMono16, ARV_PIXEL_FORMAT_MONO_16},
    {PixelFormat::kRgb8, ARV_PIXEL_FORMAT_RGB_8_PACKED},
    {PixelFormat::kBgr8, ARV_PIXEL_FORMAT_BGR_8_PACKED},
    {PixelFormat::kYuyv, ARV_PIXEL_FORMAT_YUV_422_YUYV_PACKED},
    {PixelFormat::kBayerRggb8, ARV_PIXEL_FORMAT_BAYER_RG_8},
};

bool FromArvPixelFormat(ArvPixelFormat f, PixelFormat* out) {
  for (const PixelMapping& m : kPixelMappings) {
    if (m.arv == f) {
      *out = m.plumb;
      return true;
    }
  }
  return false;
}

bool IsIpv4(const std::string& s) {
  in_addr a{};
  return inet_pton(AF_INET, s.c_str(), &a) == 1;
}

bool IsLoopback(const std::string& ip) { return ip.rfind("127.", 0) == 0; }

struct AravisOptions {
  std::string packet_size;  // "", "auto" or a number.
  int64_t packet_delay_ns = -1;
  int packet_resend = -1;
  int64_t packet_timeout_us = -1;
  int64_t initial_packet_timeout_us = -1;
  int64_t frame_retention_us = -1;
  int64_t socket_buffer_bytes = 0;
  int packet_socket = -1;
  bool clock_host = false;
  bool ptp = false;
  double ptp_utc_offset_s = 37.0;
  bool copy = false;
  // Where the camera's timestamp falls in the exposure (the frame's time is the mid-exposure):
  // start (GigE Vision cameras latch their timestamp at the exposure / frame start), end, or
  // as_is (no correction).
  enum class Latch { kStart, kEnd, kAsIs } timestamp_latch = Latch::kStart;
  std::string features;
  // Lost-camera detection: after probe_after_ms without a frame the control channel is probed
  // (GVCP READREG from a socket of our own, so that Aravis' 5 x 500 ms retries do not apply),
  // probe_timeout_ms per attempt, probe_retries attempts.
  int64_t probe_after_ms = 500;
  int64_t probe_timeout_ms = 200;
  int64_t probe_retries = 3;
};

Status ReadPacketSize(const io::YamlValue& v, AravisOptions* o) {
  if (v.node().IsScalar() && v.node().text == "auto") {
    o->packet_size = "auto";
    return Status::Ok();
  }
  const StatusOr<int64_t> size =
      v.Integer(io::IntRange::Closed(64, std::numeric_limits<gint>::max()));
  if (!size.ok()) return v.Error("must be auto or an integer >= 64, got " + v.node().Describe());
  o->packet_size = std::to_string(*size);
  return Status::Ok();
}

// The per-camera options (StreamConfig::options, plumbd.yaml `cameras[].options`).
const io::OptionTable<AravisOptions>& AravisOptionTable() {
  using O = AravisOptions;
  using io::IntRange;
  static const auto* table =
      &(*new io::OptionTable<O>("aravis option"))
           .Custom(
               "packet_size", &ReadPacketSize, [](const O& o) { return o.packet_size; },
               "GigE Vision packet size, bytes, or auto (negotiated)")
           .Int("packet_delay_ns", &O::packet_delay_ns, IntRange::AtLeast(0),
                "inter-packet delay, ns (GigE Vision)")
           .Enum("packet_resend", &O::packet_resend, io::ZeroOne<int>(),
                 "0 | 1: ask for lost packets")
           .Int("packet_timeout_us", &O::packet_timeout_us, IntRange::AtLeast(0),
                "wait for a missing packet, us")
           .Int("initial_packet_timeout_us", &O::initial_packet_timeout_us, IntRange::AtLeast(0),
                "wait for the first packet of a frame, us")
           .Int("frame_retention_us", &O::frame_retention_us, IntRange::AtLeast(1000),
                "wait for an incomplete frame, us")
           .Int("socket_buffer_bytes", &O::socket_buffer_bytes, IntRange::AtLeast(65536),
                "receive buffer of the stream socket, bytes")
           .Enum("packet_socket", &O::packet_socket, io::ZeroOne<int>(),
                 "0 | 1: the packet socket (default: off on loopback)")
           .Enum("clock", &O::clock_host,
                 std::vector<std::pair<std::string, bool>>{{"device", false}, {"host", true}},
                 "device | host: the frame timestamps")
           .Enum("ptp", &O::ptp, io::ZeroOne<bool>(), "0 | 1: enable PTP (IEEE 1588) on the camera")
           .Number("ptp_utc_offset_s", &O::ptp_utc_offset_s, io::Range{},
                   "TAI - UTC of PTP timestamps, seconds")
           .Enum("copy", &O::copy, io::ZeroOne<bool>(),
                 "0 | 1: copy frames out of the driver buffers")
           .Enum("timestamp_latch", &O::timestamp_latch,
                 std::vector<std::pair<std::string, O::Latch>>{{"exposure_start", O::Latch::kStart},
                                                               {"exposure_end", O::Latch::kEnd},
                                                               {"as_is", O::Latch::kAsIs}},
                 "exposure_start | exposure_end | as_is: where the camera stamps the exposure")
           .Text("features", &O::features,
                 "GenICam features set after configuration (arv_device_set_features_from_string)")
           .Int("probe_after_ms", &O::probe_after_ms, IntRange::AtLeast(10),
                "probe the control channel after this long without a frame, ms")
           .Int("probe_timeout_ms", &O::probe_timeout_ms, IntRange::AtLeast(1),
                "each probe's timeout, ms")
           .Int("probe_retries", &O::probe_retries, IntRange::AtLeast(1),
                "probes before the camera is lost");
  return *table;
}

StatusOr<AravisOptions> ParseOptions(const std::map<std::string, std::string>& options,
                                     const std::string& camera) {
  AravisOptions o;
  PLUMB_RETURN_IF_ERROR(AravisOptionTable().ReadMap(options, "camera '" + camera + "'", &o));
  return o;
}

std::vector<std::string> TakeStrings(const char** strings, guint n) {
  std::vector<std::string> out;
  if (strings == nullptr) return out;
  for (guint i = 0; i < n; ++i) {
    if (strings[i] != nullptr) out.emplace_back(strings[i]);
  }
  g_free(strings);
  return out;
}

// Whether a GigE Vision camera answers on its control port: a GVCP READREG of the bootstrap
// Version register (0x0000) sent from a socket of our own. Any acknowledge, even one refusing
// access, proves the camera alive; "connection refused" (an ICMP port unreachable: nothing
// listens at the address any more) and silence through every attempt prove it gone. Returns ""
// when it answered, else why it is considered lost.
// `refused` tells the two apart: silence may also be a camera that ignores other hosts.
std::string GvcpProbe(const std::string& ip, int64_t timeout_ms, int64_t attempts, bool* refused) {
  *refused = false;
  in_addr address{};
  if (inet_pton(AF_INET, ip.c_str(), &address) != 1) return "";  // Not probeable: assume alive.
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return "";
  sockaddr_in peer{};
  peer.sin_family = AF_INET;
  peer.sin_port = htons(kGvcpPort);
  peer.sin_addr = address;
  // Connected, so that an ICMP port unreachable comes back as ECONNREFUSED.
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&peer), sizeof(peer)) != 0) {
    std::string why = std::string("cannot reach the control port: ") + std::strerror(errno);
    ::close(fd);
    return why;
  }
  static std::atomic<uint16_t> next_id{0x7000};
  std::string why = "no reply to " + std::to_string(attempts) + " GVCP probes of " +
                    std::to_string(timeout_ms) + " ms";
  for (int64_t attempt = 0; attempt < attempts; ++attempt) {
    uint16_t id = next_id.fetch_add(1);
    if (id == 0) id = next_id.fetch_add(1);  // 0 is not a valid request id.
    // Header: key 0x42, flags (ack required), command READREG_CMD 0x0080, length 4, request id;
    // then the register address.
    const uint8_t command[12] = {0x42,
                                 0x01,
                                 0x00,
                                 0x80,
                                 0x00,
                                 0x04,
                                 static_cast<uint8_t>(id >> 8),
                                 static_cast<uint8_t>(id & 0xff),
                                 0x00,
                                 0x00,
                                 0x00,
                                 0x00};
    if (::send(fd, command, sizeof(command), 0) < 0) {
      if (errno == ECONNREFUSED) {
        why = "its control port refuses connections";
        *refused = true;
        break;
      }
      continue;
    }
    const int64_t deadline = MonotonicNowNs() + timeout_ms * 1'000'000;
    while (true) {
      const int64_t left_ms = (deadline - MonotonicNowNs()) / 1'000'000;
      if (left_ms <= 0) break;
      pollfd p{fd, POLLIN, 0};
      const int n = ::poll(&p, 1, static_cast<int>(left_ms));
      if (n <= 0) {
        if (n < 0 && errno == EINTR) continue;
        break;
      }
      uint8_t ack[64];
      const ssize_t got = ::recv(fd, ack, sizeof(ack), 0);
      if (got < 0) {
        if (errno == ECONNREFUSED) {
          ::close(fd);
          *refused = true;
          return "its control port refuses connections";
        }
        break;
      }
      // Acknowledge: status, answer READREG_ACK 0x0081, length, ack id.
      if (got >= 8 && ack[2] == 0x00 && ack[3] == 0x81 &&
          (static_cast<uint16_t>(ack[6]) << 8 | ack[7]) == id) {
        ::close(fd);
        return "";
      }
    }
  }
  ::close(fd);
  return why;
}

bool HasProperty(gpointer object, const char* name) {
  return g_object_class_find_property(G_OBJECT_GET_CLASS(object), name) != nullptr;
}

class AravisSourceImpl final : public AravisSource {
 public:
  AravisSourceImpl(ArvCamera* camera, DeviceInfo info)
      : camera_(camera), device_(arv_camera_get_device(camera)), info_(std::move(info)) {
    is_gv_ = arv_camera_is_gv_device(camera_) != FALSE;
    control_lost_handler_ = g_signal_connect(device_, "control-lost",
                                             G_CALLBACK(&AravisSourceImpl::OnControlLost), this);
    GError* error = nullptr;
    const char* mode =
        is_gv_ && arv_camera_is_feature_available(camera_, "GevGVSPExtendedIDMode", nullptr)
            ? arv_camera_get_string(camera_, "GevGVSPExtendedIDMode", &error)
            : nullptr;
    g_clear_error(&error);
    extended_ids_ = !is_gv_ || (mode != nullptr && std::string(mode) == "On");
  }

  ~AravisSourceImpl() override {
    if (running_) (void)Stop();
    if (control_lost_handler_ != 0) g_signal_handler_disconnect(device_, control_lost_handler_);
    if (control_lost_) {
      // The finalizers of a camera that is gone retry their GVCP commands (leaving control,
      // clearing the stream channel) and wait out the heartbeat: seconds in which the daemon's
      // shutdown and the other cameras' teardown would block. Nothing of ours is referenced any
      // more, so they run on a thread of their own.
      ArvStream* stream = lost_stream_;
      ArvCamera* camera = camera_;
      std::thread([stream, camera] {
        if (stream != nullptr) g_object_unref(stream);
        g_object_unref(camera);
      }).detach();
      return;
    }
    if (lost_stream_ != nullptr) g_object_unref(lost_stream_);
    g_object_unref(camera_);
  }

  const DeviceInfo& info() const override { return info_; }

  Status Configure(const StreamConfig& config) override {
    if (running_) {
      return FailedPrecondition(Name() + ": Configure() while streaming; call Stop() first");
    }
    std::lock_guard<std::mutex> lock(control_mutex_);
    Status s = ConfigureLocked(config);
    if (!s.ok() && control_lost_) return Unavailable(Name() + " stopped answering: " + s.message());
    return s;
  }

  Status Start() override {
    if (running_) return FailedPrecondition(Name() + " is already streaming");
    if (!configured_) PLUMB_RETURN_IF_ERROR(Configure(config_));
    std::lock_guard<std::mutex> lock(control_mutex_);
    if (control_lost_) return Unavailable(Name() + " stopped answering (control channel lost)");
    GError* error = nullptr;
    if (is_gv_) {
      const bool loopback = IsLoopback(info_.address);
      const bool packet_socket =
          options_.packet_socket >= 0 ? options_.packet_socket == 1 : !loopback;
      arv_camera_gv_set_stream_options(camera_, packet_socket
                                                    ? ARV_GV_STREAM_OPTION_NONE
                                                    : ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
    }
    ArvStream* stream = arv_camera_create_stream(camera_, nullptr, nullptr, &error);
    if (stream == nullptr) {
      return Unavailable(Name() + ": cannot create the stream: " + TakeError(&error));
    }
    if (is_gv_) {
      const int64_t socket_buffer =
          options_.socket_buffer_bytes > 0
              ? options_.socket_buffer_bytes
              : std::max<int64_t>(4 * static_cast<int64_t>(payload_), 4 << 20);
      g_object_set(stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_FIXED, "socket-buffer-size",
                   static_cast<gint>(std::min<int64_t>(socket_buffer, 1 << 30)), nullptr);
      if (options_.packet_resend >= 0 && HasProperty(stream, "packet-resend")) {
        g_object_set(stream, "packet-resend",
                     options_.packet_resend == 1 ? ARV_GV_STREAM_PACKET_RESEND_ALWAYS
                                                 : ARV_GV_STREAM_PACKET_RESEND_NEVER,
                     nullptr);
      }
      auto set_uint = [&](const char* property, int64_t value) {
        if (value >= 0 && HasProperty(stream, property)) {
          g_object_set(stream, property, static_cast<guint>(value), nullptr);
        }
      };
      set_uint("packet-timeout", options_.packet_timeout_us);
      set_uint("initial-packet-timeout", options_.initial_packet_timeout_us);
      set_uint("frame-retention", options_.frame_retention_us);
    }
    for (int i = 0; i < config_.buffer_count; ++i) {
      arv_stream_push_buffer(stream, arv_buffer_new_allocate(payload_));
    }
    {
      std::lock_guard<std::mutex> stats_lock(stats_mutex_);
      stream_ = stream;
    }
    accounting_.Restart(extended_ids_ ? 64 : 16, !extended_ids_);
    clock_.Reset();
    arv_camera_start_acquisition(camera_, &error);
    if (error != nullptr) {
      const std::string m = TakeError(&error);
      ReleaseStream();
      return Unavailable(Name() + ": cannot start acquisition: " + m);
    }
    last_alive_ns_ = MonotonicNowNs();
    running_ = true;
    return Status::Ok();
  }

  StatusOr<Frame> NextFrame(std::chrono::milliseconds timeout) override {
    if (!running_) return FailedPrecondition(Name() + ": NextFrame() before Start()");
    const int64_t deadline = MonotonicNowNs() + static_cast<int64_t>(timeout.count()) * 1'000'000;
    const int64_t probe_after_ns = options_.probe_after_ms * 1'000'000;
    while (true) {
      if (control_lost_) return Unavailable(Name() + " stopped answering (control channel lost)");
      // Wait for a frame until the deadline, or until the silence calls for a probe.
      const int64_t now = MonotonicNowNs();
      const int64_t wake = std::min(deadline, last_alive_ns_ + probe_after_ns);
      const int64_t wait_us = std::max<int64_t>(0, (wake - now) / 1000);
      ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream_, static_cast<guint64>(wait_us));
      if (buffer == nullptr) {
        if (MonotonicNowNs() - last_alive_ns_ >= probe_after_ns) {
          const std::string lost = ProbeAlive();
          if (!lost.empty()) {
            return Unavailable(Name() + " stopped answering (no frame for " +
                               std::to_string((MonotonicNowNs() - last_alive_ns_) / 1'000'000) +
                               " ms, then " + lost + ")");
          }
        }
        if (control_lost_) return Unavailable(Name() + " stopped answering (control channel lost)");
        if (MonotonicNowNs() < deadline) continue;
        accounting_.CountTimeout();
        return DeadlineExceeded(Name() + ": no frame within " + std::to_string(timeout.count()) +
                                " ms");
      }
      last_alive_ns_ = MonotonicNowNs();
      const ArvBufferStatus status = arv_buffer_get_status(buffer);
      const guint64 frame_id = arv_buffer_get_frame_id(buffer);
      if (frame_id == 0 && status != ARV_BUFFER_STATUS_SUCCESS) {
        // A buffer that failed before any packet told its block id (0 is reserved in GigE
        // Vision) is counted as incomplete, but must not move the counter: unwrapped, 0 reads as
        // a jump to the wrap point that counts the ids up to it as dropped and makes every later
        // frame "late" (seen under load: 135 frames accounted for a span of 42).
        accounting_.CountIncomplete();
        arv_stream_push_buffer(stream_, buffer);
        continue;
      }
      const uint64_t sequence = accounting_.Sequence(frame_id);
      if (status != ARV_BUFFER_STATUS_SUCCESS) {
        accounting_.CountIncomplete();
        PLUMB_LOG(kDebug, kLogCategory)
            << Name() << ": frame " << sequence << " incomplete (status "
            << static_cast<int>(status) << ")";
        arv_stream_push_buffer(stream_, buffer);
        continue;
      }
      StatusOr<Frame> frame = MakeFrame(buffer, sequence);
      if (!frame.ok()) {
        accounting_.CountIncomplete();
        arv_stream_push_buffer(stream_, buffer);
        return frame.status();
      }
      accounting_.CountDelivered(*frame);
      return frame;
    }
  }

  Status Stop() override {
    if (!running_) return Status::Ok();
    running_ = false;
    std::lock_guard<std::mutex> lock(control_mutex_);
    GError* error = nullptr;
    std::string failure;
    if (!control_lost_) {
      arv_camera_stop_acquisition(camera_, &error);
      if (error != nullptr) failure = TakeError(&error);
    }
    ReleaseStream();
    if (!failure.empty()) return IoError(Name() + ": cannot stop acquisition: " + failure);
    return Status::Ok();
  }

  bool SupportsSoftwareTrigger() const override {
    std::lock_guard<std::mutex> lock(control_mutex_);
    GError* error = nullptr;
    const bool ok = arv_camera_is_software_trigger_supported(camera_, &error) != FALSE;
    g_clear_error(&error);
    return ok;
  }

  Status SoftwareTrigger() override {
    if (trigger_ != TriggerMode::kSoftware) {
      return FailedPrecondition(Name() + " is not configured for software trigger (trigger is " +
                                TriggerModeName(trigger_) + ")");
    }
    if (!running_) return FailedPrecondition(Name() + ": SoftwareTrigger() before Start()");
    if (control_lost_) return Unavailable(Name() + " stopped answering (control channel lost)");
    std::lock_guard<std::mutex> lock(control_mutex_);
    GError* error = nullptr;
    arv_camera_software_trigger(camera_, &error);
    if (error != nullptr) {
      const std::string m = TakeError(&error);
      if (control_lost_) return Unavailable(Name() + " stopped answering: " + m);
      return IoError(Name() + ": software trigger failed: " + m);
    }
    return Status::Ok();
  }

  CaptureStats stats() const override { return accounting_.stats(); }

  AravisStreamStatistics stream_statistics() const override {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    if (stream_ == nullptr) return last_stream_statistics_;
    return ReadStreamStatistics(stream_);
  }

  std::string genicam_pixel_format() const override { return genicam_format_; }

 private:
  std::string Name() const { return "camera '" + info_.id + "'"; }

  static void OnControlLost(ArvDevice*, gpointer self) {
    auto* source = static_cast<AravisSourceImpl*>(self);
    source->control_lost_ = true;
    PLUMB_LOG(kWarning, kLogCategory) << source->Name() << ": control channel lost";
  }

  static AravisStreamStatistics ReadStreamStatistics(ArvStream* stream) {
    AravisStreamStatistics s;
    guint64 completed = 0, failures = 0, underruns = 0;
    arv_stream_get_statistics(stream, &completed, &failures, &underruns);
    s.completed_buffers = completed;
    s.failures = failures;
    s.underruns = underruns;
    if (ARV_IS_GV_STREAM(stream)) {
      s.missing_packets = arv_stream_get_info_uint64_by_name(stream, "n_missing_packets");
      s.resend_requests = arv_stream_get_info_uint64_by_name(stream, "n_resend_requests");
      s.received_packets = arv_stream_get_info_uint64_by_name(stream, "n_received_packets");
    }
    return s;
  }

  void ReleaseStream() {
    ArvStream* stream = nullptr;
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      stream = stream_;
      if (stream != nullptr) last_stream_statistics_ = ReadStreamStatistics(stream);
      stream_ = nullptr;
    }
    if (stream != nullptr) {
      arv_stream_set_emit_signals(stream, FALSE);
      if (control_lost_) {
        // Released with the camera, off this thread (see the destructor).
        if (lost_stream_ != nullptr) g_object_unref(lost_stream_);
        lost_stream_ = stream;
      } else {
        g_object_unref(stream);  // Frames still out hold their own reference.
      }
    }
  }

  // Probes the control channel; "" when the camera answered, else why it is lost (and control
  // is marked lost). GigE cameras get our own GVCP probe with the configured timeout; others an
  // Aravis register read.
  std::string ProbeAlive() {
    std::string lost;
    bool refused = false;
    const bool own_probe = is_gv_ && !info_.address.empty() && !gvcp_probe_unanswered_;
    if (own_probe) {
      lost = GvcpProbe(info_.address, options_.probe_timeout_ms, options_.probe_retries, &refused);
    }
    if (!own_probe || (!lost.empty() && !refused)) {
      // No probe of our own, or silence (which a camera in exclusive access may also give to a
      // host other than its controller): ask through Aravis' control channel, which retries.
      std::lock_guard<std::mutex> lock(control_mutex_);
      GError* error = nullptr;
      guint32 value = 0;
      arv_device_read_register(device_, 0x0000, &value, &error);
      if (error != nullptr) {
        lost = (lost.empty() ? "" : lost + ", and ") +
               "no reply on the control channel: " + TakeError(&error);
      } else if (!lost.empty()) {
        PLUMB_LOG(kInfo, kLogCategory)
            << Name() << " does not answer GVCP probes from another socket; "
            << "probing through the control channel from now on";
        gvcp_probe_unanswered_ = true;
        lost.clear();
      }
    }
    if (!lost.empty()) {
      PLUMB_LOG(kWarning, kLogCategory) << Name() << ": " << lost;
      control_lost_ = true;
      return lost;
    }
    last_alive_ns_ = MonotonicNowNs();
    return "";
  }

  StatusOr<Frame> MakeFrame(ArvBuffer* buffer, uint64_t sequence) {
    const ArvBufferPayloadType type = arv_buffer_get_payload_type(buffer);
    if (type != ARV_BUFFER_PAYLOAD_TYPE_IMAGE && type != ARV_BUFFER_PAYLOAD_TYPE_CHUNK_DATA &&
        type != ARV_BUFFER_PAYLOAD_TYPE_EXTENDED_CHUNK_DATA) {
      return InvalidArgument(Name() + ": frame " + std::to_string(sequence) +
                             " is not an image (GVSP payload type " +
                             std::to_string(static_cast<int>(type)) + ")");
    }
    const ArvPixelFormat arv_format = arv_buffer_get_image_pixel_format(buffer);
    PixelFormat format;
    if (!FromArvPixelFormat(arv_format, &format)) {
      char hex[16];
      std::snprintf(hex, sizeof(hex), "0x%08x", static_cast<unsigned>(arv_format));
      return InvalidArgument(Name() + ": frame " + std::to_string(sequence) + " has pixel format " +
                             hex + ", which plumb cannot represent");
    }
    const int width = arv_buffer_get_image_width(buffer);
    const int height = arv_buffer_get_image_height(buffer);
    guint32 x_padding = 0, y_padding = 0;
    arv_buffer_get_image_padding(buffer, reinterpret_cast<gint*>(&x_padding),
                                 reinterpret_cast<gint*>(&y_padding));
    size_t size = 0;
    const auto* data = static_cast<const uint8_t*>(arv_buffer_get_image_data(buffer, &size));
    const int64_t row = static_cast<int64_t>(width) * BytesPerPixel(format);
    const int64_t stride = row + x_padding;
    const int64_t needed = height > 0 ? stride * (height - 1) + row : 0;
    if (width <= 0 || height <= 0 || data == nullptr || static_cast<int64_t>(size) < needed) {
      return InvalidArgument(Name() + ": frame " + std::to_string(sequence) + " holds " +
                             std::to_string(size) + " bytes, but a " + std::to_string(width) + "x" +
                             std::to_string(height) + " " + PixelFormatName(format) +
                             " image needs " + std::to_string(needed));
    }
    Frame frame;
    frame.camera_id = info_.id;
    frame.sequence = sequence;
    const int64_t device_ns = static_cast<int64_t>(arv_buffer_get_timestamp(buffer));
    const int64_t system_ns = static_cast<int64_t>(arv_buffer_get_system_timestamp(buffer));
    const int64_t arrival_ns = system_ns > 0 ? system_ns : RealtimeNowNs();
    frame.device_timestamp_ns = device_ns > 0 ? device_ns : -1;
    if (options_.clock_host || device_ns <= 0) {
      frame.timestamp_ns = arrival_ns;
    } else {
      if (options_.ptp) {
        frame.timestamp_ns =
            device_ns - static_cast<int64_t>(std::llround(options_.ptp_utc_offset_s * 1e9));
      } else {
        frame.timestamp_ns = clock_.Map(device_ns, arrival_ns);
      }
      // The device's stamp moved to mid-exposure (the clock mapping stays on the raw stamps).
      const int64_t shift =
          options_.timestamp_latch == AravisOptions::Latch::kAsIs
              ? 0
              : MidExposureNs(0, options_.timestamp_latch == AravisOptions::Latch::kStart,
                              exposure_ns_);
      frame.timestamp_ns += shift;
      frame.device_timestamp_ns += shift;
    }
    if (options_.copy) {
      Frame copy = Frame::FromPixels(std::vector<uint8_t>(data, data + needed), width, height,
                                     format, static_cast<int>(stride));
      copy.camera_id = frame.camera_id;
      copy.sequence = frame.sequence;
      copy.timestamp_ns = frame.timestamp_ns;
      copy.device_timestamp_ns = frame.device_timestamp_ns;
      arv_stream_push_buffer(stream_, buffer);
      return copy;
    }
    frame.image.data = data;
    frame.image.width = width;
    frame.image.height = height;
    frame.image.stride_bytes = static_cast<int>(stride);
    frame.image.format = format;
    ArvStream* stream = ARV_STREAM(g_object_ref(stream_));
    frame.storage = std::shared_ptr<const void>(data, [stream, buffer](const void*) {
      arv_stream_push_buffer(stream, buffer);  // Back into the pool of the stream it came from.
      g_object_unref(stream);
    });
    return frame;
  }

  // Configure() as stages, each a GenICam feature group; the first failure stops it. The options
  // are read first: a bad option changes nothing on the camera.
  Status ConfigureLocked(const StreamConfig& config) {
    PLUMB_ASSIGN_OR_RETURN(AravisOptions options, ParseOptions(config.options, info_.id));
    if (config.buffer_count < 1) {
      return InvalidArgument(Name() + ": buffer_count must be >= 1, got " +
                             std::to_string(config.buffer_count));
    }
    PLUMB_RETURN_IF_ERROR(SetPixelFormat(config));
    PLUMB_RETURN_IF_ERROR(SetRegion(config));
    PLUMB_RETURN_IF_ERROR(SetFrameRate(config));
    PLUMB_RETURN_IF_ERROR(SetExposure(config));
    PLUMB_RETURN_IF_ERROR(SetGain(config));
    PLUMB_RETURN_IF_ERROR(SetTrigger(config));
    PLUMB_RETURN_IF_ERROR(SetTransport(options));
    PLUMB_RETURN_IF_ERROR(ReadPayload());
    ReadExposureAndShutter();
    options_ = options;
    config_ = config;
    trigger_ = config.trigger;
    configured_ = true;
    return Status::Ok();
  }

  // "<camera>: cannot set <what>: <the GError's message>" (and clears it).
  Status CannotSet(const std::string& what, GError** error) const {
    return InvalidArgument(Name() + ": cannot set " + what + ": " + TakeError(error));
  }

  // The first GenICam name of the format that the camera offers.
  Status SetPixelFormat(const StreamConfig& config) {
    GError* error = nullptr;
    if (config.pixel_format.empty()) return Status::Ok();
    PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(PixelFormat format, ParsePixelFormat(config.pixel_format),
                                        Name());
    guint n = 0;
    const char** names = arv_camera_dup_available_pixel_formats_as_strings(camera_, &n, &error);
    std::vector<std::string> offered = TakeStrings(names, n);
    g_clear_error(&error);
    std::string chosen;
    for (const std::string& name : GenicamPixelFormatNames(format)) {
      for (const std::string& o : offered) {
        if (o == name && chosen.empty()) chosen = name;
      }
    }
    if (chosen.empty()) {
      return InvalidArgument(Name() + " does not offer pixel format " + config.pixel_format +
                             " (offers: " + Join(offered) + ")");
    }
    arv_camera_set_pixel_format_from_string(camera_, chosen.c_str(), &error);
    if (error != nullptr) return CannotSet("pixel format " + chosen, &error);
    return Status::Ok();
  }

  // The ROI, checked against the sensor and read back (cameras round to their increments).
  Status SetRegion(const StreamConfig& config) {
    GError* error = nullptr;
    if (!(config.width > 0 || config.height > 0 || config.offset_x > 0 || config.offset_y > 0)) {
      return Status::Ok();
    }
    gint x0 = 0, y0 = 0, w0 = 0, h0 = 0;
    arv_camera_get_region(camera_, &x0, &y0, &w0, &h0, &error);
    if (error != nullptr) return CannotSet("region (reading it)", &error);
    const int w = config.width > 0 ? config.width : w0;
    const int h = config.height > 0 ? config.height : h0;
    gint wmin = 0, wmax = 0, hmin = 0, hmax = 0;
    arv_camera_get_width_bounds(camera_, &wmin, &wmax, &error);
    g_clear_error(&error);
    arv_camera_get_height_bounds(camera_, &hmin, &hmax, &error);
    g_clear_error(&error);
    gint sensor_w = 0, sensor_h = 0;
    arv_camera_get_sensor_size(camera_, &sensor_w, &sensor_h, &error);
    g_clear_error(&error);
    if (w < wmin || (wmax > 0 && w > wmax) || h < hmin || (hmax > 0 && h > hmax) ||
        (sensor_w > 0 && config.offset_x + w > sensor_w) ||
        (sensor_h > 0 && config.offset_y + h > sensor_h)) {
      return InvalidArgument(
          Name() + ": region " + std::to_string(w) + "x" + std::to_string(h) + "+" +
          std::to_string(config.offset_x) + "+" + std::to_string(config.offset_y) +
          " is outside the sensor (" + std::to_string(sensor_w) + "x" + std::to_string(sensor_h) +
          ", width " + std::to_string(wmin) + ".." + std::to_string(wmax) + ", height " +
          std::to_string(hmin) + ".." + std::to_string(hmax) + ")");
    }
    arv_camera_set_region(camera_, config.offset_x, config.offset_y, w, h, &error);
    if (error != nullptr) return CannotSet("region", &error);
    gint x = 0, y = 0, rw = 0, rh = 0;
    arv_camera_get_region(camera_, &x, &y, &rw, &rh, &error);
    g_clear_error(&error);
    if (x != config.offset_x || y != config.offset_y || rw != w || rh != h) {
      return InvalidArgument(Name() + " rounded the region " + std::to_string(w) + "x" +
                             std::to_string(h) + "+" + std::to_string(config.offset_x) + "+" +
                             std::to_string(config.offset_y) + " to " + std::to_string(rw) + "x" +
                             std::to_string(rh) + "+" + std::to_string(x) + "+" +
                             std::to_string(y) + " (check its increments)");
    }
    return Status::Ok();
  }

  // The frame rate, within the camera's bounds.
  Status SetFrameRate(const StreamConfig& config) {
    GError* error = nullptr;
    if (config.frame_rate_hz <= 0) return Status::Ok();
    if (!arv_camera_is_frame_rate_available(camera_, &error)) {
      g_clear_error(&error);
      return Unimplemented(Name() + " has no frame rate control");
    }
    double lo = 0, hi = 0;
    arv_camera_get_frame_rate_bounds(camera_, &lo, &hi, &error);
    g_clear_error(&error);
    if (hi > 0 && (config.frame_rate_hz < lo || config.frame_rate_hz > hi)) {
      return InvalidArgument(Name() + ": frame rate " + std::to_string(config.frame_rate_hz) +
                             " Hz is outside " + std::to_string(lo) + ".." + std::to_string(hi) +
                             " Hz");
    }
    arv_camera_set_frame_rate(camera_, config.frame_rate_hz, &error);
    if (error != nullptr) return CannotSet("frame rate", &error);
    return Status::Ok();
  }

  // The exposure time (for mid-exposure timestamps; 0 when the camera has no ExposureTime) and
  // the shutter (GenICam SensorShutterMode: Global / GlobalReset / Rolling), as configured.
  void ReadExposureAndShutter() {
    GError* error = nullptr;
    exposure_ns_ = 0;
    if (arv_camera_is_exposure_time_available(camera_, nullptr)) {
      const double us = arv_camera_get_exposure_time(camera_, &error);
      if (error == nullptr && us > 0) exposure_ns_ = std::llround(us * 1000.0);
      g_clear_error(&error);
    }
    info_.shutter = ShutterKind::kUnknown;
    if (arv_camera_is_feature_available(camera_, "SensorShutterMode", nullptr)) {
      const char* mode = arv_device_get_string_feature_value(device_, "SensorShutterMode", &error);
      if (error == nullptr && mode != nullptr) {
        const std::string m = mode;
        if (m == "Global" || m == "GlobalReset") info_.shutter = ShutterKind::kGlobal;
        if (m == "Rolling") info_.shutter = ShutterKind::kRolling;
      }
      g_clear_error(&error);
    }
  }

  // Manual exposure (auto exposure off).
  Status SetExposure(const StreamConfig& config) {
    GError* error = nullptr;
    if (config.exposure_us <= 0) return Status::Ok();
    if (!arv_camera_is_exposure_time_available(camera_, &error)) {
      g_clear_error(&error);
      return Unimplemented(Name() + " has no exposure time control");
    }
    if (arv_camera_is_exposure_auto_available(camera_, nullptr)) {
      arv_camera_set_exposure_time_auto(camera_, ARV_AUTO_OFF, &error);
      g_clear_error(&error);
    }
    double lo = 0, hi = 0;
    arv_camera_get_exposure_time_bounds(camera_, &lo, &hi, &error);
    g_clear_error(&error);
    if (hi > 0 && (config.exposure_us < lo || config.exposure_us > hi)) {
      return InvalidArgument(Name() + ": exposure " + std::to_string(config.exposure_us) +
                             " us is outside " + std::to_string(lo) + ".." + std::to_string(hi) +
                             " us");
    }
    arv_camera_set_exposure_time(camera_, config.exposure_us, &error);
    if (error != nullptr) return CannotSet("exposure time", &error);
    return Status::Ok();
  }

  // Manual gain (auto gain off).
  Status SetGain(const StreamConfig& config) {
    GError* error = nullptr;
    if (config.gain_db < 0) return Status::Ok();
    if (!arv_camera_is_gain_available(camera_, &error)) {
      g_clear_error(&error);
      return Unimplemented(Name() + " has no gain control");
    }
    if (arv_camera_is_gain_auto_available(camera_, nullptr)) {
      arv_camera_set_gain_auto(camera_, ARV_AUTO_OFF, &error);
      g_clear_error(&error);
    }
    double lo = 0, hi = 0;
    arv_camera_get_gain_bounds(camera_, &lo, &hi, &error);
    g_clear_error(&error);
    if (hi > lo && (config.gain_db < lo || config.gain_db > hi)) {
      return InvalidArgument(Name() + ": gain " + std::to_string(config.gain_db) + " is outside " +
                             std::to_string(lo) + ".." + std::to_string(hi));
    }
    arv_camera_set_gain(camera_, config.gain_db, &error);
    if (error != nullptr) return CannotSet("gain", &error);
    return Status::Ok();
  }

  // The trigger mode, then continuous acquisition.
  Status SetTrigger(const StreamConfig& config) {
    GError* error = nullptr;
    switch (config.trigger) {
      case TriggerMode::kFreeRun:
        arv_camera_clear_triggers(camera_, &error);
        if (error != nullptr) return CannotSet("free-run (clearing triggers)", &error);
        break;
      case TriggerMode::kSoftware:
        if (!arv_camera_is_software_trigger_supported(camera_, &error)) {
          g_clear_error(&error);
          return Unimplemented(Name() + " has no software trigger");
        }
        arv_camera_set_trigger(camera_, "Software", &error);
        if (error != nullptr) return CannotSet("software trigger", &error);
        break;
      case TriggerMode::kHardware: {
        guint n = 0;
        const char** names = arv_camera_dup_available_trigger_sources(camera_, &n, &error);
        std::vector<std::string> sources = TakeStrings(names, n);
        g_clear_error(&error);
        bool found = false;
        for (const std::string& s : sources) found = found || s == config.trigger_source;
        if (!found) {
          return InvalidArgument(Name() + " has no trigger source '" + config.trigger_source +
                                 "' (offers: " + Join(sources) + ")");
        }
        arv_camera_set_trigger(camera_, config.trigger_source.c_str(), &error);
        if (error != nullptr) {
          return CannotSet("hardware trigger on " + config.trigger_source, &error);
        }
        break;
      }
    }
    arv_camera_set_acquisition_mode(camera_, ARV_ACQUISITION_MODE_CONTINUOUS, &error);
    if (error != nullptr) return CannotSet("continuous acquisition mode", &error);
    return Status::Ok();
  }

  // GigE Vision packet size and delay, PTP, and the raw features of the options.
  Status SetTransport(const AravisOptions& options) {
    GError* error = nullptr;
    if (is_gv_ && !options.packet_size.empty()) {
      if (options.packet_size == "auto") {
        arv_camera_gv_auto_packet_size(camera_, &error);
        if (error != nullptr) return CannotSet("packet size (auto)", &error);
      } else {
        int64_t size = 0;  // Checked by ParseOptions.
        io::ParseInt64(options.packet_size, &size);
        arv_camera_gv_set_packet_size(camera_, static_cast<gint>(size), &error);
        if (error != nullptr) return CannotSet("packet size " + options.packet_size, &error);
      }
    }
    if (is_gv_ && options.packet_delay_ns >= 0) {
      arv_camera_gv_set_packet_delay(camera_, options.packet_delay_ns, &error);
      if (error != nullptr) return CannotSet("packet delay", &error);
    }
    if (options.ptp) {
      const char* feature = nullptr;
      if (arv_camera_is_feature_available(camera_, "PtpEnable", nullptr)) {
        feature = "PtpEnable";
      } else if (arv_camera_is_feature_available(camera_, "GevIEEE1588", nullptr)) {
        feature = "GevIEEE1588";
      }
      if (feature == nullptr) {
        return Unimplemented(Name() + " has no PTP support (neither PtpEnable nor GevIEEE1588)");
      }
      arv_camera_set_boolean(camera_, feature, TRUE, &error);
      if (error != nullptr) return CannotSet(std::string(feature) + "=true", &error);
    }
    if (!options.features.empty()) {
      if (!arv_device_set_features_from_string(device_, options.features.c_str(), &error)) {
        return CannotSet("features '" + options.features + "'", &error);
      }
    }
    return Status::Ok();
  }

  // What the stream needs to know: the current GenICam format and the payload size.
  Status ReadPayload() {
    GError* error = nullptr;
    const char* current = arv_camera_get_pixel_format_as_string(camera_, &error);
    g_clear_error(&error);
    genicam_format_ = current != nullptr ? current : "";
    payload_ = arv_camera_get_payload(camera_, &error);
    if (error != nullptr || payload_ == 0) {
      g_clear_error(&error);
      return Unavailable(Name() + " reports no payload size");
    }
    return Status::Ok();
  }

  ArvCamera* camera_;
  ArvDevice* device_;  // Owned by camera_.
  ArvStream* stream_ = nullptr;
  ArvStream* lost_stream_ = nullptr;
  bool gvcp_probe_unanswered_ = false;  // The camera ignores our own probes (grab thread only).  //
                                        // The stream of a lost camera, released with it.
  gulong control_lost_handler_ = 0;
  DeviceInfo info_;
  bool is_gv_ = false;
  bool extended_ids_ = false;
  StreamConfig config_;
  AravisOptions options_;
  int64_t exposure_ns_ = 0;  // At Configure(); 0 = unknown.
  TriggerMode trigger_ = TriggerMode::kFreeRun;
  std::atomic<bool> control_lost_{false};
  std::atomic<bool> running_{false};
  bool configured_ = false;
  size_t payload_ = 0;
  std::string genicam_format_;
  std::atomic<int64_t> last_alive_ns_{0};
  FrameAccounting accounting_;
  DeviceClockMapper clock_;
  mutable std::mutex control_mutex_;  // GenICam / GVCP access.
  mutable std::mutex stats_mutex_;    // stream_ pointer, last statistics.
  AravisStreamStatistics last_stream_statistics_;
};

}  // namespace

std::vector<std::string> GenicamPixelFormatNames(PixelFormat format) {
  switch (format) {
    case PixelFormat::kMono8:
      return {"Mono8"};
    case PixelFormat::kMono16:
      return {"Mono16"};
    case PixelFormat::kRgb8:
      return {"RGB8", "RGB8Packed"};
    case PixelFormat::kBgr8:
      return {"BGR8", "BGR8Packed"};
    case PixelFormat::kYuyv:
      return {"YUV422_8", "YUV422_YUYV_Packed", "YUYV422Packed"};
    case PixelFormat::kBayerRggb8:
      return {"BayerRG8"};
  }
  return {};
}

AravisBackend::AravisBackend() = default;
AravisBackend::~AravisBackend() = default;

Status AravisBackend::Initialize(const std::map<std::string, std::string>& options) {
  struct BackendOptions {
    bool enable_fake_interface = false;
  };
  static const auto* table =
      &(*new io::OptionTable<BackendOptions>("aravis backend option"))
           .Enum("enable_fake_interface", &BackendOptions::enable_fake_interface,
                 io::ZeroOne<bool>(), "0 | 1: Aravis' fake camera (tests)");
  BackendOptions o;
  PLUMB_RETURN_IF_ERROR(table->ReadMap(options, "backends.aravis", &o));
  if (o.enable_fake_interface) arv_enable_interface("Fake");
  return Status::Ok();
}

StatusOr<std::vector<DeviceInfo>> AravisBackend::Enumerate() {
  std::lock_guard<std::mutex> lock(AravisSystemMutex());
  arv_update_device_list();
  std::vector<DeviceInfo> devices;
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    DeviceInfo d;
    d.backend = "aravis";
    auto str = [](const char* s) { return s != nullptr ? std::string(s) : std::string(); };
    d.id = str(arv_get_device_id(i));
    d.model = str(arv_get_device_vendor(i)) + " " + str(arv_get_device_model(i));
    d.serial = str(arv_get_device_serial_nbr(i));
    d.address = str(arv_get_device_address(i));
    devices.push_back(std::move(d));
  }
  return devices;
}

StatusOr<std::unique_ptr<FrameSource>> AravisBackend::Open(const std::string& device_id) {
  if (device_id.empty()) return InvalidArgument("aravis: empty camera id");
  std::lock_guard<std::mutex> lock(AravisSystemMutex());
  std::string target = device_id;
  std::string address;
  if (IsIpv4(device_id)) {
    address = device_id;
  } else {
    std::vector<std::string> known;
    std::vector<unsigned> matches;
    // The list of the last discovery first (a discovery takes a second), then a fresh one.
    for (int attempt = 0; attempt < 2 && matches.empty(); ++attempt) {
      if (attempt == 1 || arv_get_n_devices() == 0) arv_update_device_list();
      known.clear();
      for (unsigned i = 0; i < arv_get_n_devices(); ++i) {
        auto eq = [&](const char* s) { return s != nullptr && device_id == s; };
        if (eq(arv_get_device_id(i)) || eq(arv_get_device_serial_nbr(i)) ||
            eq(arv_get_device_physical_id(i)) || eq(arv_get_device_address(i))) {
          matches.push_back(i);
        }
        if (arv_get_device_id(i) != nullptr) known.emplace_back(arv_get_device_id(i));
      }
    }
    if (matches.empty()) {
      return NotFound("no Aravis camera matches '" + device_id + "' (found: " + Join(known) + ")");
    }
    if (matches.size() > 1) {
      return InvalidArgument("camera id '" + device_id + "' matches " +
                             std::to_string(matches.size()) + " Aravis cameras; use the full id");
    }
    target = arv_get_device_id(matches[0]);
    if (arv_get_device_address(matches[0]) != nullptr) {
      address = arv_get_device_address(matches[0]);
    }
  }
  GError* error = nullptr;
  ArvCamera* camera = arv_camera_new(target.c_str(), &error);
  if (camera == nullptr) {
    return NotFound("cannot open Aravis camera '" + device_id + "': " + TakeError(&error));
  }
  DeviceInfo info;
  info.backend = "aravis";
  info.id = device_id;
  auto str = [](const char* s) { return s != nullptr ? std::string(s) : std::string(); };
  const std::string vendor = str(arv_camera_get_vendor_name(camera, &error));
  g_clear_error(&error);
  const std::string model = str(arv_camera_get_model_name(camera, &error));
  g_clear_error(&error);
  info.model = vendor + " " + model;
  info.serial = str(arv_camera_get_device_serial_number(camera, &error));
  g_clear_error(&error);
  if (arv_camera_is_gv_device(camera)) {
    GSocketAddress* socket_address =
        arv_gv_device_get_device_address(ARV_GV_DEVICE(arv_camera_get_device(camera)));
    GInetAddress* inet =
        socket_address != nullptr && G_IS_INET_SOCKET_ADDRESS(socket_address)
            ? g_inet_socket_address_get_address(G_INET_SOCKET_ADDRESS(socket_address))
            : nullptr;
    if (inet != nullptr) {
      gchar* s = g_inet_address_to_string(inet);
      address = s;
      g_free(s);
    }
  }
  info.address = address;
  return std::unique_ptr<FrameSource>(new AravisSourceImpl(camera, std::move(info)));
}

}  // namespace plumb

PLUMB_REGISTER_BACKEND(aravis, AravisBackend)
