// SPDX-License-Identifier: Apache-2.0
// The main loop of plumbd: state machine, LCM in/out, persistence, publication, systemd.
#include "daemon/daemon.h"

#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <lcm/lcm-cpp.hpp>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "daemon/capture_runner.h"
#include "daemon/collector.h"
#include "daemon/control_socket.h"
#include "daemon/event_log.h"
#include "daemon/http_command.h"
#include "daemon/http_server.h"
#include "daemon/lcm_messages.h"
#include "daemon/live_page.h"
#include "daemon/live_page_report.h"
#include "daemon/sd_notify.h"
#include "daemon/signed_message.h"
#include "daemon/state_directory.h"
#include "daemon/udp_drops.h"
#include "solver/io/calibration_json.h"
#include "solver/io/observations_csv.h"
#include "solver/io/text_file.h"
#include "solver/logging.h"
#include "solver/math/constants.h"
#include "solver/network/pose_watch.h"

namespace plumb::plumbd {
namespace {

using Clock = std::chrono::steady_clock;
constexpr char kLogCategory[] = "daemon";
constexpr int kQueueCapacity = 100000;      // Messages waiting per subscription (~30 MB at most).
constexpr size_t kMaxWatchPoints = 200000;  // The watch's collection is emptied beyond this.
constexpr int64_t kDiskProbeBytes = 64 << 10;  // Room a paused collection needs to resume.

enum class State : int8_t {
  kIdle = status_t::STATE_IDLE,
  kCollecting = status_t::STATE_COLLECTING,
  kSolving = status_t::STATE_SOLVING,
  kPublishing = status_t::STATE_PUBLISHING,
  kError = status_t::STATE_ERROR,
};

// Counts repeated warnings instead of flooding the log: the first few of each kind are logged,
// the rest only counted; the status carries the newest distinct ones.
class Warnings {
 public:
  void Add(const std::string& kind, const std::string& text) {
    int& n = counts_[kind];
    ++n;
    if (n <= 3 || (n & (n - 1)) == 0) {
      PLUMB_LOG(kWarning, kLogCategory)
          << text << (n > 3 ? " (" + std::to_string(n) + " times)" : "");
    }
    const std::string line = n > 1 ? text + " [" + std::to_string(n) + "x]" : text;
    for (auto it = recent_.begin(); it != recent_.end(); ++it) {
      if (it->first == kind) {
        recent_.erase(it);
        break;
      }
    }
    recent_.emplace_back(kind, line);
    while (recent_.size() > 8) recent_.pop_front();
  }
  std::vector<std::string> Recent() const {
    std::vector<std::string> out;
    for (const auto& r : recent_) out.push_back(r.second);
    return out;
  }

 private:
  std::map<std::string, int> counts_;
  std::deque<std::pair<std::string, std::string>> recent_;
};

// The last calibration_t as a one-event LCM log, replaced atomically.
Status SaveCalibrationMessage(const std::string& path, const std::string& channel,
                              const std::vector<uint8_t>& bytes) {
  const std::string tmp = path + ".tmp";
  std::remove(tmp.c_str());
  PLUMB_ASSIGN_OR_RETURN(auto w, EventLogWriter::Open(tmp));
  PLUMB_RETURN_IF_ERROR(w->Append(channel, NowMicros(), bytes.data(), bytes.size()));
  PLUMB_RETURN_IF_ERROR(w->Close());
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return IoError("renaming " + tmp + " to " + path + ": " + std::strerror(errno));
  }
  return Status::Ok();
}

}  // namespace

class Daemon::Impl {
 public:
  Impl(DaemonConfig config, DaemonOptions options, DaemonHooks hooks)
      : config_(std::move(config)), options_(std::move(options)), hooks_(std::move(hooks)) {
    if (!options_.state_directory.empty()) config_.state_directory = options_.state_directory;
  }

  Status Run();

 private:
  // The stages of Run(): the signalfd and the wake eventfd (signals blocked first); one turn of
  // the main loop's input (LCM, signals, wake-ups, the control socket, the live page's
  // commands), waiting at most until the next timer; the SIGHUP reload, which falls back to the
  // running config when the new one fails (non-OK only when even that cannot be set up again).
  Status OpenLoopFds(int* sig_fd);
  Status ServeInput(int sig_fd);
  Status Reload();

  // Setup / teardown of everything that depends on the config (rebuilt on SIGHUP).
  Status Setup();
  void Teardown();
  Status SetupSolver(const std::vector<CameraInfo>& cameras);
  Status SetupSecurity();

  // LCM handlers (main thread).
  void OnCommand(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void OnSignedCommand(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void OnObservation(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void OnSignedObservation(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  // Verifies a signed envelope of `fingerprint`'s type; counts and warns when refused.
  std::optional<std::vector<uint8_t>> Verify(const lcm::ReceiveBuffer* rbuf,
                                             const std::string& channel, int64_t fingerprint);
  void CountRefusal(Refusal why, const std::string& channel, const std::string& text);
  // The command's effect, after its authentication; returns the reply text.
  std::string HandleCommand(const command_t& m, const std::string& via);
  void HandleObservation(const uint8_t* data, uint32_t size);
  ControlReply OnControlRequest(const std::vector<uint8_t>& request, const ControlPeer& peer);
  HttpReply OnHttpCommand(const HttpCommandRequest& request);
  void OnStatus(const lcm::ReceiveBuffer* rbuf, const std::string& channel);

  // State machine.
  void Start(int hanging, const std::string& why);
  void StopCollecting(const std::string& why);
  void BeginSolve(const std::string& why);
  void FinishSolve();
  void Reset();
  void EnterError(const std::string& message);
  void SetState(State s, const std::string& message);
  void SaveSession();
  // Publication of a calibration (a solve's or a pose repair's): LCM, the state directory
  // (with `solved`'s observations.csv when given), the live page; starts the report of a solve
  // and the watch of a success.
  void PublishCalibration(Calibration calibration, const Dataset* solved, double seconds,
                          const std::string& reason);
  void StartReport(const std::string& folder);
  void PollReport();

  // The bumped-camera watch of the last published calibration.
  void StartWatch(const Calibration& calibration);
  void WatchObservation(const BeadObservation& observation, int hanging);
  void UpdateWatch();
  void RepairCamera(int camera);

  // The live page.
  void SetupHttp();
  void PublishLive(const status_v2_t& status);

  void Tick();
  void PublishStatus();
  status_v2_t CurrentStatusV2() const;
  status_v3_t CurrentStatus() const;  // status_v2_t's fields and the refusal counters.
  // `v3` and the fault counters (collector, LCM receive drops, lost and reopened cameras).
  status_v4_t CurrentStatusV4(const status_v3_t& v3) const;
  void PublishCalibrationMessage(const std::vector<uint8_t>& bytes);
  void Publish(const std::string& channel, const std::vector<uint8_t>& bytes);
  std::string StatusLine() const;
  void Reply(int64_t request_id, const std::string& text);

  DaemonConfig config_;
  DaemonOptions options_;
  DaemonHooks hooks_;
  SystemdNotifier notifier_ = SystemdNotifier::FromEnvironment();

  std::unique_ptr<lcm::LCM> lcm_;
  std::mutex publish_mutex_;  // lcm::LCM::publish from camera threads and the main loop.
  std::unique_ptr<CaptureRunner> capture_;
  std::optional<StateDirectory> state_dir_;
  std::unique_ptr<Collector> collector_;
  std::unique_ptr<EventLogWriter> log_;
  // Collection paused by a failed log write (disk full): resumed once a probe write succeeds.
  bool disk_paused_ = false;
  Clock::time_point disk_retry_;
  Session session_;
  bool fresh_state_ = false;

  State state_ = State::kIdle;
  std::string state_message_ = "idle";
  std::string reply_;
  Clock::time_point reply_until_;
  Warnings warnings_;
  int64_t bad_messages_ = 0;
  int64_t ignored_observations_ = 0;
  std::string last_reply_;  // The text of the last Reply(), for the control socket.

  // Authentication (kept across reloads: the counters are since the start of the process).
  std::optional<Verifier> verifier_;  // With the key file's key, or role all's local key.
  bool key_from_file_ = false;        // Else nobody else can sign: no signed command channel.
  std::unique_ptr<ControlSocket> control_;
  struct Refused {
    int64_t unsigned_messages = 0, bad_signature = 0, wrong_key = 0, replayed = 0, stale = 0,
            malformed = 0;
  } refused_;
  int64_t control_commands_ = 0;

  // Frames and drops reported by capture hosts (role solver), by camera id.
  struct RemoteCamera {
    int64_t frames = 0;
    int64_t drops = 0;
    int64_t incomplete = 0;
    float frame_rate_hz = 0;
    int8_t state = status_v2_t::CAMERA_UNKNOWN;
  };
  std::map<std::string, RemoteCamera> remote_cameras_;

  // The solve in flight.
  struct SolveJob {
    std::thread thread;
    std::mutex mutex;
    bool done = false;
    std::optional<StatusOr<Calibration>> result;
    Clock::time_point started;
    int64_t num_instants = 0;
    Dataset dataset;  // What is solved (read by the solve thread until it is joined).
  };
  std::unique_ptr<SolveJob> job_;
  int wake_fd_ = -1;  // eventfd: the solve finished.

  std::vector<uint8_t> last_calibration_;     // The last good calibration_t, republished.
  std::vector<uint8_t> last_calibration_v2_;  // Its calibration_v2_t, republished beside it.

  // What the live page shows of the last calibration.
  std::optional<Calibration> last_result_;     // The last published, good or failed.
  std::optional<Calibration> last_published_;  // The last good one (the watched).
  double last_solve_seconds_ = 0.0;
  std::string last_reason_;  // A repair's reason, "" for a solve.
  std::string report_path_;  // The last solve's report.html, once written.
  std::string report_error_;
  std::unique_ptr<ReportJob> report_job_;
  // The observations.csv of the last calibration with one (its history folder), for the report
  // of a repair; "" = none.
  std::string last_observations_csv_;
  std::unique_ptr<HttpServer> http_;
  // POST /api/command, only with a key file: the request threads' mailbox, and the verifier of
  // the HTTP key derived from the command key (kept across reloads with the same key, like
  // verifier_, so that a reload does not forget the nonces seen).
  std::shared_ptr<HttpCommandMailbox> http_commands_;
  std::optional<Verifier> http_verifier_;
  LiveView live_view_;

  // The watch: observations arriving after the calibration (not collecting), grouped into
  // instants by their own collector, fed to the PoseWatch of the published calibration.
  struct Watch {
    std::optional<PoseWatch> watch;
    std::unique_ptr<Collector> collector;
    std::vector<int> calibration_index;  // Rig camera index -> calibration camera, or -1.
    size_t consumed = 0;                 // Points of the collector's dataset already fed.
    int64_t instants = 0;                // Instants fed.
    std::map<int, int64_t> flagged_at;   // Flagged camera -> `instants` when flagged.
  } watch_;
  std::map<std::string, std::string> moved_;  // Camera id -> what the watch found, for the page.
  Clock::time_point next_status_, next_watchdog_, next_republish_;
  bool stop_ = false;
  bool reload_ = false;
};

DaemonHooks DefaultHooks();  // daemon_hooks.cc

Daemon::Daemon(DaemonConfig config, DaemonOptions options, DaemonHooks hooks)
    : impl_(std::make_unique<Impl>(std::move(config), std::move(options), std::move(hooks))) {}
Daemon::~Daemon() = default;
Status Daemon::Run() { return impl_->Run(); }

Status Daemon::Impl::OpenLoopFds(int* sig_fd) {
  // Signals are taken through a signalfd by the main loop; block them before any thread exists
  // so that every later thread inherits the mask.
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGHUP);
  if (pthread_sigmask(SIG_BLOCK, &mask, nullptr) != 0) return Internal("pthread_sigmask failed");
  ::signal(SIGPIPE, SIG_IGN);
  ::signal(SIGXFSZ, SIG_IGN);  // A file size limit shows as EFBIG from write(), like ENOSPC.
  *sig_fd = ::signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);
  if (*sig_fd < 0) return Internal(std::string("signalfd: ") + std::strerror(errno));
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) {
    ::close(*sig_fd);
    return Internal(std::string("eventfd: ") + std::strerror(errno));
  }
  return Status::Ok();
}

Status Daemon::Impl::ServeInput(int sig_fd) {
  const auto now = Clock::now();
  auto next = std::min(next_status_, next_watchdog_);
  if (config_.publish.republish_period_s > 0 && !last_calibration_.empty()) {
    next = std::min(next, next_republish_);
  }
  int timeout_ms =
      static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(next - now).count());
  timeout_ms = std::clamp(timeout_ms, 0, 50);  // The collector is drained at >= 20 Hz.
  std::vector<pollfd> fds = {
      {lcm_->getFileno(), POLLIN, 0}, {sig_fd, POLLIN, 0}, {wake_fd_, POLLIN, 0}};
  if (control_) control_->AppendPollFds(&fds);
  const int n = ::poll(fds.data(), static_cast<nfds_t>(fds.size()), timeout_ms);
  if (n < 0 && errno != EINTR) return Internal(std::string("poll: ") + std::strerror(errno));
  if (n > 0 && (fds[0].revents & POLLIN)) {
    // Drain what is queued, but give the timers a turn every few hundred messages.
    for (int i = 0; i < 500 && lcm_->handleTimeout(0) > 0; ++i) {
    }
  }
  if (n > 0 && (fds[1].revents & POLLIN)) {
    signalfd_siginfo info{};
    while (::read(sig_fd, &info, sizeof(info)) == sizeof(info)) {
      if (info.ssi_signo == SIGHUP) {
        reload_ = true;
      } else {
        PLUMB_LOG(kInfo, kLogCategory) << "signal " << info.ssi_signo << ": shutting down";
        stop_ = true;
      }
    }
  }
  if (n > 0 && (fds[2].revents & POLLIN)) {
    uint64_t v;
    (void)::read(wake_fd_, &v, sizeof(v));
  }
  if (control_) {
    // Also when nothing is ready: a silent client's timeout runs out.
    control_->Service(fds, [this](const std::vector<uint8_t>& request, const ControlPeer& peer) {
      return OnControlRequest(request, peer);
    });
  }
  if (http_commands_) {
    http_commands_->Serve(
        [this](const HttpCommandRequest& request) { return OnHttpCommand(request); });
  }
  return Status::Ok();
}

Status Daemon::Impl::Reload() {
  (void)notifier_.Reloading();
  auto fresh = LoadConfig(options_.config_path, options_.overrides);
  if (!fresh.ok()) {
    warnings_.Add("reload",
                  "reload refused, keeping the running config: " + fresh.status().message());
    (void)notifier_.Ready(StatusLine());
    return Status::Ok();
  }
  PLUMB_LOG(kInfo, kLogCategory) << "SIGHUP: reloading " << fresh->source;
  DaemonConfig previous = config_;
  Teardown();
  config_ = *fresh;
  if (!options_.state_directory.empty()) config_.state_directory = options_.state_directory;
  Status status = Setup();
  if (!status.ok()) {
    warnings_.Add("reload",
                  "the new config failed (" + status.message() + "); back to the previous one");
    Teardown();
    config_ = previous;
    PLUMB_RETURN_IF_ERROR(Setup());
  }
  (void)notifier_.Ready(StatusLine());
  return Status::Ok();
}

Status Daemon::Impl::Run() {
  int sig_fd = -1;
  PLUMB_RETURN_IF_ERROR(OpenLoopFds(&sig_fd));
  Status status = Setup();
  if (!status.ok()) {
    Teardown();
    ::close(sig_fd);
    ::close(wake_fd_);
    return status;
  }
  (void)notifier_.Ready(StatusLine());
  PLUMB_LOG(kInfo, kLogCategory) << "ready: role " << RoleName(config_.role) << ", "
                                 << StatusLine();

  while (!stop_) {
    status = ServeInput(sig_fd);
    if (!status.ok()) break;
    if (job_) {
      bool done;
      {
        std::lock_guard<std::mutex> lock(job_->mutex);
        done = job_->done;
      }
      if (done) FinishSolve();
    }
    Tick();
    if (reload_ && !job_) {
      reload_ = false;
      status = Reload();
      if (!status.ok()) break;
    }
  }
  (void)notifier_.Stopping();
  if (job_ && job_->thread.joinable()) job_->thread.join();  // Finish the solve in flight.
  if (job_) FinishSolve();
  Teardown();
  ::close(sig_fd);
  ::close(wake_fd_);
  wake_fd_ = -1;
  PLUMB_LOG(kInfo, kLogCategory) << "stopped";
  return status;
}

Status Daemon::Impl::Setup() {
  LogLevel level;
  if (ParseLogLevel(config_.log_level, &level)) SetLogLevel(level);
  lcm_ = std::make_unique<lcm::LCM>(config_.lcm.url);
  if (!lcm_->good()) {
    return Unavailable("LCM could not be started with URL '" + config_.lcm.url +
                       "' (for udpm:// the host needs a multicast route, e.g. `ip route add "
                       "224.0.0.0/4 dev lo` for a single host)");
  }
  PLUMB_RETURN_IF_ERROR(SetupSecurity());
  // LCM queues at most 30 messages per subscription by default and silently drops the rest
  // when the handler falls behind a burst; 16 cameras at 60 fps need far more.
  lcm_->subscribe(config_.lcm.command_channel, &Impl::OnCommand, this)
      ->setQueueCapacity(kQueueCapacity);
  if (verifier_ && key_from_file_) {
    lcm_->subscribe(SignedChannel(config_.lcm.command_channel), &Impl::OnSignedCommand, this)
        ->setQueueCapacity(kQueueCapacity);
  }

  std::vector<CameraInfo> cameras;
  if (config_.RunsCapture()) {
    PLUMB_ASSIGN_OR_RETURN(capture_,
                           CaptureRunner::Start(config_, [this](const bead_observation_t& m) {
                             const std::vector<uint8_t> bytes = Encode(m);
                             if (!verifier_) {
                               Publish(config_.lcm.observations_channel, bytes);
                               return;
                             }
                             // The key is only read: camera threads may sign concurrently.
                             auto envelope = SignMessage(verifier_->key(), bytes, NowNanos());
                             if (envelope.ok()) {
                               Publish(SignedChannel(config_.lcm.observations_channel), *envelope);
                             }
                           }));
    for (const std::string& w : capture_->warnings()) warnings_.Add("camera:" + w, w);
    for (const CameraCaptureInfo& c : capture_->Cameras()) {
      cameras.push_back(CameraInfo{c.id, c.width, c.height});
    }
  } else {
    for (const CameraConfig& c : config_.cameras) {
      cameras.push_back(CameraInfo{c.id, c.width, c.height});
    }
  }
  if (config_.RunsSolver()) {
    PLUMB_RETURN_IF_ERROR(SetupSolver(cameras));
    lcm_->subscribe(config_.lcm.observations_channel, &Impl::OnObservation, this)
        ->setQueueCapacity(kQueueCapacity);
    if (verifier_) {
      lcm_->subscribe(SignedChannel(config_.lcm.observations_channel), &Impl::OnSignedObservation,
                      this)
          ->setQueueCapacity(kQueueCapacity);
    }
    // Release 1's hosts publish status_t on the status channel only, current ones status_v2_t
    // beside it.
    lcm_->subscribe(config_.lcm.status_channel, &Impl::OnStatus, this)
        ->setQueueCapacity(kQueueCapacity);
    lcm_->subscribe(VersionedChannel(config_.lcm.status_channel, 2), &Impl::OnStatus, this)
        ->setQueueCapacity(kQueueCapacity);
  } else {
    // A capture host follows its commands only; start_on_boot starts publishing at once.
    if (config_.collection.start_on_boot) Start(0, "start_on_boot");
  }
  SetupHttp();
  const auto now = Clock::now();
  next_status_ = now;
  next_republish_ = now;
  next_watchdog_ = now;
  return Status::Ok();
}

Status Daemon::Impl::SetupSecurity() {
  const SecurityConfig& security = config_.security;
  VerifierOptions options;
  options.replay_window_s = security.replay_window_s;
  options.nonce_cache_size = security.nonce_cache_size;
  PLUMB_RETURN_IF_ERROR(options.Check());
  std::optional<HmacKey> key;
  if (!security.key_file.empty()) {
    PLUMB_ASSIGN_OR_RETURN(key, LoadKeyFile(security.key_file));
  } else if (config_.role == Role::kAll) {
    // The capture threads sign what this process's solver reads; nobody else has the key.
    PLUMB_ASSIGN_OR_RETURN(key, RandomKey());
  }
  // A reload with the same key keeps the nonces seen: a message cannot be replayed after one.
  const bool same = key && verifier_ && verifier_->key().bytes == key->bytes &&
                    key_from_file_ == !security.key_file.empty();
  if (!key) {
    verifier_.reset();
  } else if (!same) {
    verifier_.emplace(std::move(*key), options);
  }
  key_from_file_ = !security.key_file.empty();
  if (key_from_file_) {
    PLUMB_LOG(kInfo, kLogCategory)
        << "signed LCM messages: key " << verifier_->key().id << " from " << security.key_file;
  }
  if (security.allow_unsigned_commands) {
    warnings_.Add("security:commands",
                  "security.allow_unsigned_commands is on: anyone on the LCM network can "
                  "command this daemon (closed networks only)");
  }
  if (security.allow_unsigned_observations && config_.RunsSolver()) {
    warnings_.Add("security:observations",
                  "security.allow_unsigned_observations is on: anyone on the LCM network can "
                  "add observations (closed networks only)");
  }
  if (config_.role == Role::kCapture && !verifier_) {
    warnings_.Add("security:capture",
                  "no security.key_file: observations are published unsigned, and a solver "
                  "accepts them only with security.allow_unsigned_observations");
  }
  const std::string path = ControlSocketPath(security);
  if (!path.empty()) {
    ControlSocketOptions socket_options;
    socket_options.path = path;
    auto opened = ControlSocket::Open(socket_options);
    if (opened.ok()) {
      control_ = std::move(*opened);
      PLUMB_LOG(kInfo, kLogCategory) << "control socket " << path << " (mode 0660)";
    } else if (!security.control_socket.empty()) {
      return opened.status();  // Asked for by the config: a start without it is wrong.
    } else {
      warnings_.Add("control-socket", opened.status().message() +
                                          "; plumb ctl cannot reach this daemon (set "
                                          "security.control_socket)");
    }
  }
  return Status::Ok();
}

Status Daemon::Impl::SetupSolver(const std::vector<CameraInfo>& cameras) {
  PLUMB_ASSIGN_OR_RETURN(state_dir_, StateDirectory::Open(config_.state_directory));
  fresh_state_ = ::access((state_dir_->path() + "/session.json").c_str(), F_OK) != 0;
  auto session = state_dir_->LoadSession();
  if (!session.ok()) {
    // A corrupt session file must not keep the service down: start idle, say why.
    warnings_.Add("session", session.status().message() + "; starting idle");
    session_ = Session{};
  } else {
    session_ = *session;
  }

  Rig rig;
  rig.string = config_.string;
  rig.cameras = cameras;
  // Cameras whose size only their frames tell: the size the collection was made with.
  for (CameraInfo& c : rig.cameras) {
    auto known = session_.image_sizes.find(c.id);
    if ((c.width <= 0 || c.height <= 0) && known != session_.image_sizes.end()) {
      c.width = known->second.first;
      c.height = known->second.second;
    }
  }
  collector_ = std::make_unique<Collector>(rig, config_.collection);
  if (auto last = ReadCalibrationJson(state_dir_->CalibrationJsonPath()); last.ok()) {
    collector_->SetTimeOffsets(TimeOffsets(*last));  // The grouping of free-running cameras.
  }

  // Resume: replay the observation log of the current collection.
  auto contents = ReadEventLog(state_dir_->ObservationLogPath());
  int64_t replayed = 0;
  if (contents.ok()) {
    for (const LogEvent& e : contents->events) {
      auto m = DecodeBeadObservation(e.data.data(), static_cast<int>(e.data.size()));
      if (!m.ok() || !CheckObservation(*m, config_.string.NumBeads()).ok()) continue;
      if (collector_->Add(ToBeadObservation(*m), m->hanging, e.timestamp_us).ok()) ++replayed;
    }
    collector_->Update(/*flush=*/true);
    if (contents->valid_bytes != contents->file_bytes) {
      warnings_.Add("log-tail", "cut a torn tail of " +
                                    std::to_string(contents->file_bytes - contents->valid_bytes) +
                                    " bytes from " + state_dir_->ObservationLogPath());
    }
    for (const std::string& w : contents->warnings) warnings_.Add("log-checksum", w);
  } else if (contents.status().code() != StatusCode::kNotFound) {
    return contents.status();
  }
  EventLogWriterOptions log_options;
  log_options.fsync_every = config_.persistence.fsync_every;
  log_options.fsync_interval =
      std::chrono::milliseconds(static_cast<int64_t>(config_.persistence.fsync_interval_s * 1000));
  PLUMB_ASSIGN_OR_RETURN(log_, EventLogWriter::Open(state_dir_->ObservationLogPath(), log_options));
  if (replayed > 0) {
    PLUMB_LOG(kInfo, kLogCategory)
        << "resumed " << replayed << " observations (" << collector_->NumInstants()
        << " instants) from " << state_dir_->ObservationLogPath();
  }

  // The last calibration, republished for late subscribers, shown and watched.
  {
    auto last = ReadEventLog(state_dir_->path() + "/calibration.lcm");
    if (last.ok() && !last->events.empty()) last_calibration_ = last->events.back().data;
    if (!last_published_ && ::access(state_dir_->CalibrationJsonPath().c_str(), R_OK) == 0) {
      auto published = ReadCalibrationJson(state_dir_->CalibrationJsonPath());
      if (published.ok() && published->success) {
        last_published_ = *published;
        last_result_ = std::move(*published);
      }
    }
    if (last_published_) StartWatch(*last_published_);
    // Release 2's message of it: rebuilt from CALIB.json, which carries what calibration_v2_t
    // adds (the reason of a repair is in its message).
    if (last_published_ && !last_calibration_.empty()) {
      int64_t id = 0;
      if (io::ParseInt64(last_published_->calibration_id, &id)) {
        last_calibration_v2_ =
            Encode(ToLcmV2(*last_published_, id, NowMicros(), last_published_->message));
      }
    }
    const std::string report = state_dir_->path() + "/current/report.html";
    std::error_code ec;
    const std::string resolved = std::filesystem::canonical(report, ec).string();
    if (report_path_.empty() && !ec) report_path_ = resolved;
    const std::string observations =
        std::filesystem::canonical(state_dir_->path() + "/current/observations.csv", ec).string();
    if (!ec) last_observations_csv_ = observations;
  }

  if (session_.collecting) {
    SetState(State::kCollecting, "resumed after a restart");
    if (capture_) capture_->SetCollecting(true, session_.hanging);
  } else if (fresh_state_ && config_.collection.start_on_boot) {
    Start(session_.hanging, "start_on_boot");
  } else {
    SetState(State::kIdle, "waiting for `start`");
  }
  return Status::Ok();
}

void Daemon::Impl::Teardown() {
  if (capture_) capture_->Stop();
  capture_.reset();
  if (log_) {
    const Status s = log_->Close();
    if (!s.ok()) {
      PLUMB_LOG(kError, kLogCategory) << s.message();
    }
  }
  log_.reset();
  watch_ = Watch{};
  collector_.reset();
  live_view_ = LiveView{};
  if (http_commands_) http_commands_->Close();  // Before the request threads are joined.
  http_.reset();
  http_commands_.reset();
  report_job_.reset();
  state_dir_.reset();
  control_.reset();
  lcm_.reset();
}

void Daemon::Impl::Publish(const std::string& channel, const std::vector<uint8_t>& bytes) {
  std::lock_guard<std::mutex> lock(publish_mutex_);
  if (lcm_) lcm_->publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
}

void Daemon::Impl::Reply(int64_t request_id, const std::string& text) {
  last_reply_ = text;
  reply_ = "request " + std::to_string(request_id) + ": " + text;
  reply_until_ = Clock::now() + std::chrono::seconds(5);
  PLUMB_LOG(kInfo, kLogCategory) << reply_;
}

void Daemon::Impl::CountRefusal(Refusal why, const std::string& channel, const std::string& text) {
  switch (why) {
    case Refusal::kUnsigned:
      ++refused_.unsigned_messages;
      break;
    case Refusal::kBadSignature:
      ++refused_.bad_signature;
      break;
    case Refusal::kWrongKey:
      ++refused_.wrong_key;
      break;
    case Refusal::kReplayed:
      ++refused_.replayed;
      break;
    case Refusal::kStale:
      ++refused_.stale;
      break;
    case Refusal::kMalformed:
      ++refused_.malformed;
      break;
    case Refusal::kNone:
      return;
  }
  warnings_.Add(std::string("refused:") + RefusalName(why) + ":" + channel,
                "refused a message on " + channel + " (" + RefusalName(why) + "): " + text);
}

std::optional<std::vector<uint8_t>> Daemon::Impl::Verify(const lcm::ReceiveBuffer* rbuf,
                                                         const std::string& channel,
                                                         int64_t fingerprint) {
  VerifyResult r =
      verifier_->Verify(rbuf->data, static_cast<int>(rbuf->data_size), fingerprint, NowNanos());
  if (r.refusal != Refusal::kNone) {
    CountRefusal(r.refusal, channel, r.why);
    return std::nullopt;
  }
  return std::move(r.payload);
}

void Daemon::Impl::OnCommand(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  auto m = DecodeCommand(rbuf->data, static_cast<int>(rbuf->data_size));
  if (!m.ok()) {
    ++bad_messages_;
    warnings_.Add("bad:" + channel,
                  "ignored a bad packet on " + channel + ": " + m.status().message());
    return;
  }
  if (!m->target.empty() && m->target != config_.name) return;  // For another instance.
  if (!config_.security.allow_unsigned_commands) {
    CountRefusal(Refusal::kUnsigned, channel,
                 "unsigned commands over LCM are not obeyed (use plumb ctl on this host, or "
                 "sign with --key; security.allow_unsigned_commands re-enables them)");
    Reply(m->request_id, "refused: unsigned command over LCM (sign it: plumb ctl --key)");
    PublishStatus();
    return;
  }
  (void)HandleCommand(*m, channel);
}

void Daemon::Impl::OnSignedCommand(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  const auto payload = Verify(rbuf, channel, command_t::getHash());
  if (!payload) return;
  auto m = DecodeCommand(payload->data(), static_cast<int>(payload->size()));
  if (!m.ok()) {
    CountRefusal(Refusal::kMalformed, channel, m.status().message());
    return;
  }
  if (!m->target.empty() && m->target != config_.name) return;
  (void)HandleCommand(*m, channel);
}

ControlReply Daemon::Impl::OnControlRequest(const std::vector<uint8_t>& request,
                                            const ControlPeer& peer) {
  const std::string who =
      "uid " + std::to_string(peer.uid) + " (pid " + std::to_string(peer.pid) + ")";
  auto m = DecodeCommand(request.data(), static_cast<int>(request.size()));
  if (!m.ok()) {
    ++bad_messages_;
    warnings_.Add("bad:control", "ignored a bad request on the control socket from " + who + ": " +
                                     m.status().message());
    return ControlReply{"refused: " + m.status().message(), {}};
  }
  if (!m->target.empty() && m->target != config_.name) {
    return ControlReply{"refused: this is plumbd '" + config_.name + "', not '" + m->target + "'",
                        Encode(CurrentStatus())};
  }
  ++control_commands_;
  PLUMB_LOG(kInfo, kLogCategory) << "control socket: " << CommandName(m->command) << " from "
                                 << who;
  const std::string text = HandleCommand(*m, "the control socket");
  const bool refused = text.find("refused") != std::string::npos;
  return ControlReply{(refused ? "refused: " : "ok: ") + text, Encode(CurrentStatus())};
}

HttpReply Daemon::Impl::OnHttpCommand(const HttpCommandRequest& request) {
  AuthenticatedCommand a = AuthenticateHttpCommand(request, &*http_verifier_, NowNanos());
  if (!a.command) {
    CountRefusal(a.refusal, "POST /api/command", a.why);
    PublishStatus();
    return a.reply;
  }
  PLUMB_LOG(kInfo, kLogCategory) << "live page: " << CommandName(a.command->command);
  const std::string text = HandleCommand(*a.command, "the live page");
  const bool refused = text.find("refused") != std::string::npos;
  const nlohmann::json j = {{"ok", !refused}, {"reply", text}};
  return HttpReply{refused ? 409 : 200,
                   j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)};
}

std::string Daemon::Impl::HandleCommand(const command_t& m, const std::string& via) {
  last_reply_.clear();
  const Status valid = CheckCommand(m);
  if (!valid.ok()) {
    ++bad_messages_;
    // One warning kind per problem ("unknown command 42", "unprintable target", ...).
    warnings_.Add("command:" + valid.message().substr(0, valid.message().find(" (")),
                  "ignored a command on " + via + ": " + valid.message());
    Reply(m.request_id, "refused: " + valid.message());
    PublishStatus();
    return last_reply_;
  }
  switch (m.command) {
    case command_t::START: {
      int hanging = session_.hanging;
      if (!m.argument.empty()) {
        int h = 0;
        if (!io::ParseInt(m.argument, &h) || h < 0 || h > 1000) {
          ++bad_messages_;
          Reply(m.request_id, "start refused: argument '" + m.argument +
                                  "' is not a hanging number in [0, 1000]");
          break;
        }
        hanging = h;
      }
      if (state_ == State::kSolving || state_ == State::kPublishing) {
        Reply(m.request_id, "start refused: a solve is running");
        break;
      }
      Start(hanging, "command");
      Reply(m.request_id, "start: collecting, hanging " + std::to_string(hanging));
      break;
    }
    case command_t::STOP:
      if (state_ == State::kCollecting || state_ == State::kError) {
        StopCollecting("stopped by command");
        Reply(m.request_id, "stop: idle");
      } else {
        Reply(m.request_id, std::string("stop: nothing to stop (") +
                                StateName(static_cast<int8_t>(state_)) + ")");
      }
      break;
    case command_t::SOLVE:
      if (!config_.RunsSolver()) {
        if (capture_) capture_->SetCollecting(false, session_.hanging);
        SetState(State::kIdle, "capture stopped (the solver instance solves)");
        Reply(m.request_id, "solve: capture stopped; the solver instance solves");
      } else if (job_) {
        Reply(m.request_id, "solve refused: a solve is already running");
      } else {
        BeginSolve("command");
        Reply(m.request_id, job_ ? "solve: solving" : "solve refused: " + state_message_);
      }
      break;
    case command_t::RESET:
      if (job_) {
        Reply(m.request_id, "reset refused: a solve is running");
      } else {
        Reset();
        Reply(m.request_id, "reset: collection discarded");
      }
      break;
    case command_t::STATUS:
      Reply(m.request_id, "status");
      break;
    default:
      break;
  }
  PublishStatus();
  return last_reply_;
}

void Daemon::Impl::OnObservation(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  if (!config_.security.allow_unsigned_observations) {
    CountRefusal(Refusal::kUnsigned, channel,
                 "unsigned observations are not accepted (capture hosts sign them with "
                 "security.key_file; security.allow_unsigned_observations re-enables them)");
    return;
  }
  HandleObservation(static_cast<const uint8_t*>(rbuf->data), rbuf->data_size);
}

void Daemon::Impl::OnSignedObservation(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  const auto payload = Verify(rbuf, channel, bead_observation_t::getHash());
  if (payload) HandleObservation(payload->data(), static_cast<uint32_t>(payload->size()));
}

void Daemon::Impl::HandleObservation(const uint8_t* data, uint32_t size) {
  const std::string& channel = config_.lcm.observations_channel;
  auto m = DecodeBeadObservation(data, static_cast<int>(size));
  if (!m.ok()) {
    ++bad_messages_;
    warnings_.Add("bad:" + channel,
                  "ignored a bad packet on " + channel + ": " + m.status().message());
    return;
  }
  const Status valid = CheckObservation(*m, config_.string.NumBeads());
  if (!valid.ok()) {
    ++bad_messages_;
    warnings_.Add("invalid-observation", "ignored an " + valid.message());
    return;
  }
  if (state_ != State::kCollecting) {
    // After a calibration: checked against it (bumped cameras), not collected.
    if (state_ == State::kIdle && collector_->dataset().rig.FindCamera(m->camera_id) >= 0) {
      WatchObservation(ToBeadObservation(*m), m->hanging);
    } else {
      ++ignored_observations_;
    }
    return;
  }
  if (collector_->dataset().rig.FindCamera(m->camera_id) < 0) {
    ++bad_messages_;
    (void)collector_->Add(ToBeadObservation(*m), m->hanging);  // Counts it.
    warnings_.Add("unknown-camera:" + m->camera_id, "ignored observations of camera '" +
                                                        m->camera_id + "' (from '" + m->source +
                                                        "'), which is not in the rig");
    return;
  }
  // Persist first: what is in the dataset is on disk.
  const int64_t received_us = NowMicros();
  const Status written = log_->Append(channel, received_us, data, size);
  if (!written.ok()) {
    EnterError(written.message() +
               "; collection paused until the state directory has room again (checked every 2 s)");
    disk_paused_ = true;
    disk_retry_ = Clock::now() + std::chrono::seconds(2);
    return;
  }
  const Status added = collector_->Add(ToBeadObservation(*m), m->hanging, received_us);
  if (!added.ok()) warnings_.Add("collector", added.message());
}

void Daemon::Impl::OnStatus(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  auto received = DecodeAnyStatus(rbuf->data, static_cast<int>(rbuf->data_size));
  if (!received.ok()) {
    ++bad_messages_;
    warnings_.Add("bad:" + channel,
                  "ignored a bad packet on " + channel + ": " + received.status().message());
    return;
  }
  const status_v2_t* m = &received->status;
  if (m->source == config_.name) return;  // Our own.
  for (int i = 0; i < m->num_cameras; ++i) {
    RemoteCamera& r = remote_cameras_[m->camera_ids[static_cast<size_t>(i)]];
    const size_t k = static_cast<size_t>(i);
    r.frames = m->frames[k];
    r.drops = m->drops[k];
    // A release-1 host's status_t has no capture health; a current host's copy of it must not
    // overwrite what its status_v2_t said.
    if (!received->extended) continue;
    r.incomplete = m->incomplete[k];
    // Relayed from another host: keep only what means something.
    r.frame_rate_hz =
        std::isfinite(m->frame_rate_hz[k]) && m->frame_rate_hz[k] >= 0 ? m->frame_rate_hz[k] : 0.0f;
    r.state = m->camera_state[k] >= status_v2_t::CAMERA_UNKNOWN &&
                      m->camera_state[k] <= status_v2_t::CAMERA_ENDED
                  ? m->camera_state[k]
                  : static_cast<int8_t>(status_v2_t::CAMERA_UNKNOWN);
  }
}

void Daemon::Impl::SetState(State s, const std::string& message) {
  state_ = s;
  state_message_ = message;
}

void Daemon::Impl::SaveSession() {
  if (!state_dir_) return;
  const Status s = state_dir_->SaveSession(session_);
  if (!s.ok()) warnings_.Add("session-save", s.message());
}

void Daemon::Impl::Start(int hanging, const std::string& why) {
  if (config_.RunsSolver()) {
    if (state_ == State::kError || !log_) {
      // Retry the persistence that failed.
      auto writer = EventLogWriter::Open(state_dir_->ObservationLogPath());
      if (!writer.ok()) {
        EnterError(writer.status().message() + "; collection paused");
        return;
      }
      log_ = std::move(*writer);
    }
    if (!session_.collecting) {
      session_.collection_started_unix_ns = NowMicros() * 1000;
    }
    session_.collecting = true;
    session_.hanging = hanging;
    SaveSession();
  } else {
    session_.hanging = hanging;
  }
  SetState(State::kCollecting, "started by " + why);
  if (capture_) capture_->SetCollecting(true, hanging);
}

void Daemon::Impl::StopCollecting(const std::string& why) {
  if (capture_) capture_->SetCollecting(false, session_.hanging);
  if (collector_) collector_->Update(/*flush=*/true);
  if (log_) (void)log_->Sync();
  session_.collecting = false;
  SaveSession();
  SetState(State::kIdle, why);
}

void Daemon::Impl::EnterError(const std::string& message) {
  if (capture_) capture_->SetCollecting(false, session_.hanging);
  if (state_ != State::kError) {
    PLUMB_LOG(kError, kLogCategory) << message;
  }
  SetState(State::kError, message);
  warnings_.Add("persist", message);
  PublishStatus();
}

void Daemon::Impl::Reset() {
  if (log_) {
    (void)log_->Close();
    log_.reset();
  }
  Status s = state_dir_ ? state_dir_->ArchiveObservationLog() : Status::Ok();
  if (!s.ok()) warnings_.Add("archive", s.message());
  if (collector_) collector_->Clear();
  if (state_dir_) {
    auto writer = EventLogWriter::Open(state_dir_->ObservationLogPath());
    if (!writer.ok()) {
      EnterError(writer.status().message());
      return;
    }
    log_ = std::move(*writer);
  }
  if (state_ == State::kError) {
    StopCollecting("reset");
  }
}

void Daemon::Impl::BeginSolve(const std::string& why) {
  if (capture_) capture_->SetCollecting(false, session_.hanging);
  collector_->Update(/*flush=*/true);
  if (log_) (void)log_->Sync();
  session_.collecting = false;
  SaveSession();
  if (collector_->NumInstants() == 0) {
    SetState(State::kIdle, "nothing collected to solve");
    return;
  }
  job_ = std::make_unique<SolveJob>();
  job_->started = Clock::now();
  job_->num_instants = collector_->NumInstants();
  SetState(State::kSolving,
           "solving " + std::to_string(job_->num_instants) + " instants (" + why + ")");
  PLUMB_LOG(kInfo, kLogCategory) << state_message_;
  SolveJob* job = job_.get();
  std::vector<std::string> left_out;
  job->dataset = collector_->SolveDataset(&left_out);
  for (const std::string& w : left_out) warnings_.Add("left-out:" + w, w);
  SolverConfig solver = config_.solver;
  std::string timing_why;
  solver.timing = ResolveSolverTiming(config_, &timing_why);
  PLUMB_LOG(kInfo, kLogCategory) << "time model " << solver.timing << " (" << timing_why << ")";
  auto solve = hooks_.solve;
  const int wake = wake_fd_;
  job->thread = std::thread([job, solver, solve, wake]() {
    std::optional<StatusOr<Calibration>> result;
    try {
      result =
          solve ? solve(job->dataset, solver) : StatusOr<Calibration>(Unimplemented("no solver"));
    } catch (const std::exception& e) {
      result = StatusOr<Calibration>(Internal(std::string("solver threw: ") + e.what()));
    }
    {
      std::lock_guard<std::mutex> lock(job->mutex);
      job->result = std::move(result);
      job->done = true;
    }
    const uint64_t one = 1;
    (void)::write(wake, &one, sizeof(one));
  });
  PublishStatus();
}

void Daemon::Impl::FinishSolve() {
  if (job_->thread.joinable()) job_->thread.join();
  StatusOr<Calibration> result = std::move(*job_->result);
  const double seconds = std::chrono::duration<double>(Clock::now() - job_->started).count();
  const std::unique_ptr<SolveJob> job = std::move(job_);
  SetState(State::kPublishing, "publishing");
  PublishStatus();

  Calibration calibration;
  if (result.ok()) {
    calibration = std::move(*result);
  } else {
    calibration.success = false;
    calibration.message = result.status().message();
    calibration.num_instants = static_cast<int>(collector_->NumInstants());
  }
  PublishCalibration(std::move(calibration), &job->dataset, seconds, "");
}

void Daemon::Impl::PublishCalibration(Calibration calibration, const Dataset* solved,
                                      double seconds, const std::string& reason) {
  const int64_t id = ++session_.last_calibration_id;
  calibration.calibration_id = std::to_string(id);
  if (calibration.created_unix_ns == 0) calibration.created_unix_ns = NowMicros() * 1000;
  const int64_t utime = NowMicros();
  const std::vector<uint8_t> bytes = Encode(ToLcm(calibration, id, utime));
  Publish(config_.lcm.calibration_channel, bytes);
  // Release 2's type on <channel>_V2: the same calibration with the cameras' clocks, the
  // suggested hangings and the reason.
  const std::vector<uint8_t> bytes_v2 =
      Encode(ToLcmV2(calibration, id, utime, reason.empty() ? "solve" : reason));
  Publish(VersionedChannel(config_.lcm.calibration_channel, 2), bytes_v2);
  std::ostringstream summary;
  if (calibration.success) {
    summary << "calibration " << id << " published: " << calibration.cameras.size()
            << " cameras, rms " << calibration.rms_px << " px";
    if (reason.empty()) {
      summary << ", solve " << seconds << " s";
    } else {
      summary << " (" << reason << ")";
    }
    last_calibration_ = bytes;
    last_calibration_v2_ = bytes_v2;
    if (collector_) collector_->SetTimeOffsets(TimeOffsets(calibration));
    next_republish_ =
        Clock::now() +
        std::chrono::milliseconds(static_cast<int64_t>(config_.publish.republish_period_s * 1000));
    if (state_dir_) {
      // A repair (no dataset of its own) reports on the observations of the calibration it
      // repairs, copied beside it.
      const std::string reused = solved == nullptr ? last_observations_csv_ : std::string();
      const bool with_observations =
          config_.report.enabled && (solved != nullptr || !reused.empty());
      auto folder = state_dir_->PublishCalibration(
          id,
          [&](const std::string& dir) {
            PLUMB_RETURN_IF_ERROR(hooks_.write_files
                                      ? hooks_.write_files(calibration, config_.publish, dir)
                                      : Status::Ok());
            // The solve's input beside it: `plumb report` and `plumb solve` can redo it.
            if (with_observations && solved != nullptr) {
              PLUMB_RETURN_IF_ERROR(WriteObservationsCsv(dir + "/observations.csv", *solved));
            } else if (with_observations) {
              std::error_code ec;
              std::filesystem::copy_file(reused, dir + "/observations.csv", ec);
              if (ec) return IoError("copy " + reused + ": " + ec.message());
            }
            return Status::Ok();
          },
          std::max(1, config_.publish.history));
      if (!folder.ok()) {
        warnings_.Add("publish-files",
                      "calibration " + std::to_string(id) +
                          " published on LCM but not written: " + folder.status().message());
      } else if (with_observations) {
        last_observations_csv_ = *folder + "/observations.csv";
        StartReport(*folder);
      }
      // The message itself, to republish after a restart.
      const Status saved = SaveCalibrationMessage(state_dir_->path() + "/calibration.lcm",
                                                  config_.lcm.calibration_channel, bytes);
      if (!saved.ok()) warnings_.Add("publish-files", saved.message());
    }
  } else {
    summary << "calibration " << id << " failed: " << calibration.message;
    warnings_.Add("solve", summary.str());
  }
  PLUMB_LOG(kInfo, kLogCategory) << summary.str();
  if (reason.empty()) {
    last_solve_seconds_ = seconds;
    if (calibration.success) moved_.clear();  // A new solve: every camera as it is now.
  }
  last_reason_ = reason;
  if (calibration.success) {
    last_published_ = calibration;
    StartWatch(calibration);
  }
  last_result_ = std::move(calibration);
  SaveSession();
  SetState(State::kIdle, summary.str());
  PublishStatus();
}

void Daemon::Impl::StartReport(const std::string& folder) {
  report_job_.reset();  // A report still being made for an older calibration is abandoned.
  report_error_.clear();
  report_path_.clear();
  const std::string calibration_json = folder + "/calibration.json";
  if (::access(calibration_json.c_str(), R_OK) != 0) {
    report_error_ = "no calibration.json in " + folder;
    warnings_.Add("report", "no report: " + report_error_);
    return;
  }
  auto job = ReportJob::Start(config_.report, calibration_json, folder + "/observations.csv",
                              folder + "/report.html");
  if (!job.ok()) {
    report_error_ = job.status().message();
    warnings_.Add("report", "no report: " + report_error_);
    return;
  }
  report_job_ = std::move(*job);
}

void Daemon::Impl::PollReport() {
  if (!report_job_) return;
  const std::optional<Status> done = report_job_->Poll();
  if (!done) return;
  if (done->ok()) {
    report_path_ = report_job_->out_html();
    report_error_.clear();
    PLUMB_LOG(kInfo, kLogCategory) << "report written: " << report_path_;
  } else {
    report_error_ = done->message();
    warnings_.Add("report", "no report: " + report_error_);
  }
  report_job_.reset();
  PublishStatus();
}

void Daemon::Impl::StartWatch(const Calibration& calibration) {
  watch_ = Watch{};
  if (capture_) capture_->SetWatching(0.0);
  if (!config_.watch.enabled || !collector_) return;
  PoseWatchOptions options;
  options.window_instants = config_.watch.window_instants;
  options.confirm_instants = config_.watch.confirm_instants;
  options.false_alarm_probability = config_.watch.false_alarm_probability;
  options.systematic_px = config_.watch.systematic_px;
  options.repair_instants = config_.watch.repair_instants;
  auto watch = PoseWatch::Create(calibration, options);
  if (!watch.ok()) {
    PLUMB_LOG(kInfo, kLogCategory) << "no bumped-camera watch: " << watch.status().message();
    return;
  }
  watch_.watch = std::move(*watch);
  const Rig& rig = collector_->dataset().rig;
  for (const CameraInfo& c : rig.cameras) {
    watch_.calibration_index.push_back(calibration.FindCamera(c.id));
  }
  CollectionConfig collection = config_.collection;
  collection.max_instants = std::numeric_limits<int>::max();
  collection.min_instant_interval_s = 0.0;
  watch_.collector = std::make_unique<Collector>(rig, collection);
  // Role all: its own trackers keep feeding the watch while it is not collecting.
  if (capture_) capture_->SetWatching(config_.watch.track_interval_s);
}

void Daemon::Impl::WatchObservation(const BeadObservation& observation, int hanging) {
  if (!watch_.collector) {
    ++ignored_observations_;
    return;
  }
  if (!watch_.collector->Add(observation, hanging).ok()) ++ignored_observations_;
}

void Daemon::Impl::UpdateWatch() {
  if (!watch_.collector || !watch_.watch) return;
  Collector& collector = *watch_.collector;
  collector.Update(/*flush=*/false);
  const std::vector<BeadPoint>& points = collector.dataset().points;
  // The collector adds whole instants: group the new points by instant, in their order.
  std::vector<BeadPoint> instant;
  auto feed = [&] {
    if (instant.empty()) return;
    const Status s = watch_.watch->AddInstant(instant);
    if (!s.ok()) warnings_.Add("watch", "bumped-camera watch: " + s.message());
    ++watch_.instants;
    instant.clear();
  };
  for (size_t i = watch_.consumed; i < points.size(); ++i) {
    BeadPoint p = points[i];
    const size_t c = static_cast<size_t>(p.camera.value());
    const int index = c < watch_.calibration_index.size() ? watch_.calibration_index[c] : -1;
    if (index < 0) continue;  // A camera the calibration does not hold.
    if (!instant.empty() && instant.front().instant != p.instant) feed();
    p.camera = CameraIndex(index);
    instant.push_back(p);
  }
  feed();
  watch_.consumed = points.size();
  if (watch_.consumed > kMaxWatchPoints) {
    collector.Clear();
    watch_.consumed = 0;
  }
  const Calibration& calibration = *last_published_;
  for (int c : watch_.watch->FlaggedCameras()) {
    if (watch_.flagged_at.count(c) == 0) {
      watch_.flagged_at[c] = watch_.instants;
      const std::string& id = calibration.cameras[static_cast<size_t>(c)].camera.id;
      const std::string text = "camera " + id + " moved since calibration " +
                               calibration.calibration_id + ": " +
                               watch_.watch->cameras()[static_cast<size_t>(c)].reason;
      moved_[id] = text;
      warnings_.Add("moved:" + id, text);
      PublishStatus();
    }
    // The repair is fitted to instants after the flag only (earlier ones may predate the bump).
    if (config_.watch.repair &&
        watch_.instants - watch_.flagged_at[c] >= config_.watch.repair_instants) {
      RepairCamera(c);
      return;  // A new calibration, a new watch.
    }
  }
}

void Daemon::Impl::RepairCamera(int camera) {
  auto repair = watch_.watch->RepairPose(camera);
  Calibration repaired = *last_published_;
  CameraCalibration& cam = repaired.cameras[static_cast<size_t>(camera)];
  if (!repair.ok()) {
    warnings_.Add("repair:" + cam.camera.id,
                  "camera " + cam.camera.id +
                      " moved but its pose could not be re-solved: " + repair.status().message());
    watch_.flagged_at.erase(camera);  // Tried again after as many instants.
    watch_.flagged_at[camera] = watch_.instants;
    return;
  }
  const std::string reason =
      fmt::format("camera {} moved by {:.2f} deg ({:.1f} mm): re-solved against the others",
                  cam.camera.id, repair->rotation_change_deg, 1000 * repair->center_change_m);
  cam.cam_from_world = repair->cam_from_world;
  cam.pose_covariance = repair->pose_covariance;
  repaired.warnings.push_back(reason);
  repaired.message = reason + " (from calibration " + repaired.calibration_id + ")";
  repaired.created_unix_ns = 0;
  moved_[cam.camera.id] = reason;
  warnings_.Add("moved:" + cam.camera.id, reason);
  PublishCalibration(std::move(repaired), nullptr, 0.0, reason);
}

void Daemon::Impl::SetupHttp() {
  if (!config_.http.enabled || !config_.RunsSolver()) return;
  HttpServerOptions options;
  options.address = config_.http.address;
  options.port = config_.http.port;
  options.threads = config_.http.threads;
  options.max_request_bytes = config_.http.max_request_bytes;
  options.timeout_s = config_.http.timeout_s;
  if (verifier_ && key_from_file_) {
    HmacKey key = DeriveHttpKey(verifier_->key());
    if (!http_verifier_ || http_verifier_->key().bytes != key.bytes) {
      VerifierOptions verifier_options;
      verifier_options.replay_window_s = config_.security.replay_window_s;
      verifier_options.nonce_cache_size = config_.security.nonce_cache_size;
      http_verifier_.emplace(std::move(key), verifier_options);
    }
    // The eventfd outlives the server: Teardown() joins the request threads before Run()
    // closes it.
    http_commands_ = std::make_shared<HttpCommandMailbox>([wake = wake_fd_] {
      const uint64_t one = 1;
      (void)::write(wake, &one, sizeof(one));
    });
    options.command_handler = [mailbox = http_commands_](const HttpCommandRequest& request) {
      return mailbox->Submit(request, std::chrono::seconds(3));
    };
  } else {
    http_verifier_.reset();
  }
  auto server = HttpServer::Start(options);
  if (!server.ok()) {
    warnings_.Add("http", "no live page: " + server.status().message());
    return;
  }
  http_ = std::move(*server);
  PLUMB_LOG(kInfo, kLogCategory) << "live page at " << http_->Url()
                                 << (http_commands_ ? " (buttons: commands signed with the key)"
                                                    : " (read-only: no security.key_file)");
}

void Daemon::Impl::PublishLive(const status_v2_t& status) {
  if (!http_) return;
  Rig rig;
  if (collector_) {
    live_view_.Update(collector_->dataset());
    rig = collector_->dataset().rig;
  }
  LiveVerdict verdict;
  if (last_result_) verdict.calibration = &*last_result_;
  verdict.solve_seconds = last_solve_seconds_;
  verdict.report_available = !report_path_.empty();
  verdict.report_error = report_job_ ? "being written" : report_error_;
  verdict.reason = last_reason_;
  LiveWatch watch;
  watch.active = watch_.watch.has_value();
  watch.instants = watch_.instants;
  watch.flagged = moved_;
  if (watch_.watch && last_published_) {
    for (size_t c = 0; c < watch_.watch->cameras().size(); ++c) {
      watch.beads_checked[last_published_->cameras[c].camera.id] =
          watch_.watch->cameras()[c].num_beads;
    }
  }
  HttpContent content;
  content.page_html = LivePageHtml();
  content.status_json = LiveStatusJson(status, config_.collection, live_view_, rig, verdict, watch);
  content.report_path = report_path_;
  http_->Publish(std::move(content));
}

void Daemon::Impl::Tick() {
  const auto now = Clock::now();
  UpdateWatch();
  PollReport();
  if (collector_) {
    for (const std::string& w : collector_->TakeWarnings()) warnings_.Add("collector:" + w, w);
  }
  if (disk_paused_ && state_ == State::kError && session_.collecting && now >= disk_retry_) {
    disk_retry_ = now + std::chrono::seconds(2);
    if (state_dir_->ProbeSpace(kDiskProbeBytes).ok()) {
      disk_paused_ = false;
      Start(session_.hanging, "the state directory having room again");
    }
  }
  if (collector_ && state_ == State::kCollecting) {
    collector_->Update(/*flush=*/false);
    if (collector_->TargetsReached()) {
      const std::string why =
          "targets reached: " + std::to_string(collector_->NumInstants()) + " instants";
      PLUMB_LOG(kInfo, kLogCategory) << why;
      if (config_.collection.auto_solve) {
        BeginSolve(why);
      } else {
        StopCollecting(why);
      }
    }
  }
  if (capture_ && collector_) {
    bool learned = false;
    for (const CameraCaptureInfo& c : capture_->Cameras()) {
      if (c.width <= 0) continue;
      collector_->SetImageSize(c.id, c.width, c.height);
      auto& size = session_.image_sizes[c.id];
      learned |= size != std::make_pair(c.width, c.height);
      size = {c.width, c.height};
    }
    if (learned) SaveSession();  // Rarely: a camera's first frame, or a new format.
  }
  if (log_) {
    const Status s = log_->SyncIfDue();
    if (!s.ok() && state_ == State::kCollecting) EnterError(s.message() + "; collection paused");
  }
  if (now >= next_status_) {
    PublishStatus();
    (void)notifier_.SetStatus(StatusLine());
    next_status_ =
        now + std::chrono::milliseconds(static_cast<int64_t>(config_.status_period_s * 1000));
  }
  if (now >= next_watchdog_) {
    (void)notifier_.Watchdog();
    const auto timeout = notifier_.watchdog_timeout();
    next_watchdog_ =
        now + (timeout.count() > 0 ? std::chrono::duration_cast<Clock::duration>(timeout / 4)
                                   : std::chrono::seconds(3600));
  }
  if (config_.publish.republish_period_s > 0 && !last_calibration_.empty() &&
      now >= next_republish_) {
    Publish(config_.lcm.calibration_channel, last_calibration_);
    if (!last_calibration_v2_.empty()) {
      Publish(VersionedChannel(config_.lcm.calibration_channel, 2), last_calibration_v2_);
    }
    next_republish_ = now + std::chrono::milliseconds(
                                static_cast<int64_t>(config_.publish.republish_period_s * 1000));
  }
}

std::string Daemon::Impl::StatusLine() const {
  std::ostringstream os;
  os << StateName(static_cast<int8_t>(state_));
  if (collector_) {
    os << ", " << collector_->NumInstants() << " instants";
    if (state_ == State::kCollecting) {
      os << " (" << static_cast<int>(std::lround(100 * collector_->ProgressFraction()))
         << "% of the targets)";
    }
  }
  if (capture_) os << ", " << capture_->Cameras().size() << " cameras";
  return os.str();
}

void Daemon::Impl::PublishStatus() {
  if (!lcm_) return;
  const status_v2_t s = CurrentStatusV2();
  const status_v3_t v3 = CurrentStatus();
  Publish(VersionedChannel(config_.lcm.status_channel, 4), Encode(CurrentStatusV4(v3)));
  Publish(VersionedChannel(config_.lcm.status_channel, 3), Encode(v3));
  // The earlier layouts, for the clients of releases 1 and 2 (proto/README.md).
  Publish(VersionedChannel(config_.lcm.status_channel, 2), Encode(s));
  Publish(config_.lcm.status_channel, LegacyStatusMessage(s, config_.lcm.status_channel));
  PublishLive(s);
}

status_v3_t Daemon::Impl::CurrentStatus() const {
  status_v3_t s = ToStatusV3(CurrentStatusV2());
  s.refused_unsigned = refused_.unsigned_messages;
  s.refused_bad_signature = refused_.bad_signature;
  s.refused_wrong_key = refused_.wrong_key;
  s.refused_replayed = refused_.replayed;
  s.refused_stale = refused_.stale;
  s.refused_malformed = refused_.malformed;
  s.control_commands = control_commands_;
  return s;
}

status_v4_t Daemon::Impl::CurrentStatusV4(const status_v3_t& v3) const {
  status_v4_t s = ToStatusV4(v3);
  if (collector_) {
    const CollectorCounters& c = collector_->counters();
    s.clock_steps_back = c.clock_steps;
    s.clock_steps_forward = c.clock_forward_steps;
    s.clock_stalled = c.clock_stalled;
    s.clock_offset = c.clock_offset;
    s.waiting_dropped = c.waiting_dropped;
  }
  s.lcm_receive_drops = std::max<int64_t>(0, OwnUdpReceiveDrops());
  if (capture_) {
    std::map<std::string, size_t> index;
    for (size_t i = 0; i < s.camera_ids.size(); ++i) index[s.camera_ids[i]] = i;
    for (const CameraCaptureInfo& c : capture_->Cameras()) {
      const auto it = index.find(c.id);
      if (it == index.end()) continue;
      s.reopens[it->second] = static_cast<int64_t>(c.reopens);
      s.lost_since_utime[it->second] = c.lost_since_unix_ns / 1000;
    }
  }
  return s;
}

status_v2_t Daemon::Impl::CurrentStatusV2() const {
  status_v2_t s;
  s.utime = NowMicros();
  s.source = config_.name;
  s.state = static_cast<int8_t>(state_);
  s.message = state_message_;
  if (!reply_.empty() && Clock::now() < reply_until_) s.message += "; " + reply_;
  s.progress = collector_ ? static_cast<float>(collector_->ProgressFraction()) : 0.0f;
  s.instants_collected = collector_ ? collector_->NumInstants() : 0;
  s.instants_target = config_.collection.instants_per_camera;
  s.last_calibration_id = session_.last_calibration_id;

  std::map<std::string, CameraCaptureInfo> local;
  if (capture_) {
    for (const CameraCaptureInfo& c : capture_->Cameras()) local[c.id] = c;
  }
  std::vector<CameraProgress> progress;
  if (collector_) {
    progress = collector_->Progress();
  } else {
    for (const auto& [id, c] : local) {
      CameraProgress p;
      p.camera_id = id;
      p.observations = c.observations;
      progress.push_back(p);
    }
  }
  for (const CameraProgress& p : progress) {
    s.camera_ids.push_back(p.camera_id);
    // Frames and drops of a camera no capture host reports: what arrived of it.
    RemoteCamera camera;
    camera.frames = p.observations;
    if (auto it = local.find(p.camera_id); it != local.end()) {
      const CameraCaptureInfo& c = it->second;
      camera.frames = static_cast<int64_t>(c.stats.frames_delivered);
      camera.drops = static_cast<int64_t>(c.stats.frames_dropped);
      camera.incomplete = static_cast<int64_t>(c.stats.frames_incomplete);
      camera.frame_rate_hz = static_cast<float>(c.frame_rate_hz);
      camera.state = !c.running ? status_v2_t::CAMERA_FAILED
                     : c.ended  ? status_v2_t::CAMERA_ENDED
                                : status_v2_t::CAMERA_RUNNING;
    } else if (auto r = remote_cameras_.find(p.camera_id); r != remote_cameras_.end()) {
      camera = r->second;
    }
    s.frames.push_back(camera.frames);
    s.drops.push_back(camera.drops);
    s.incomplete.push_back(camera.incomplete);
    s.frame_rate_hz.push_back(camera.frame_rate_hz);
    s.camera_state.push_back(camera.state);
    s.observations.push_back(collector_ ? p.instants : p.observations);
    s.coverage.push_back(static_cast<float>(p.coverage));
  }
  s.num_cameras = static_cast<int32_t>(s.camera_ids.size());
  s.bad_messages = bad_messages_;
  s.warnings = warnings_.Recent();
  if (capture_) {
    for (const CameraCaptureInfo& c : capture_->Cameras()) {
      if (!c.running) s.warnings.push_back("camera '" + c.id + "' failed: " + c.error);
    }
  }
  s.num_warnings = static_cast<int32_t>(s.warnings.size());
  return s;
}

}  // namespace plumb::plumbd
