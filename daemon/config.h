// SPDX-License-Identifier: Apache-2.0
// The configuration of plumbd (/etc/plumb/plumbd.yaml): role, cameras, bead string, tracker and
// solver options, collection targets, LCM URL and channels, state directory. Parsed and validated
// once at start (and on SIGHUP); every error names the file and the key.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "capture/frame_source.h"
#include "solver/dataset.h"
#include "solver/status.h"
#include "solver/tracker/tracker.h"

namespace plumb::plumbd {

// What one plumbd instance does. Every role talks through the same LCM channels, so `all` is a
// capture and a solver instance in one process.
enum class Role {
  kAll,      // Cameras + trackers, and the solver.
  kCapture,  // Cameras + trackers; publishes bead_observation_t on the observations channel.
  kSolver,   // Subscribes to observations (of any number of capture hosts), collects, solves.
};
const char* RoleName(Role role);

// One camera (role all/capture: what to open; role solver: a camera of the rig that some capture
// host publishes).
struct CameraConfig {
  std::string id;       // Name in observations, status and calibrations ("" = the device id).
  std::string backend;  // Registry name (synthetic, aravis, v4l2, libcamera, file).
  // Backend::Open() id. "*" opens every device the backend enumerates, each named by its id.
  std::string device;
  int width = 0;  // Image size, pixels (image_size: [w, h]); 0 = taken from the device.
  int height = 0;
  StreamConfig stream;  // Requested format, ROI, rate, exposure, trigger.
};

struct LcmConfig {
  // LCM provider URL. The receive buffer is raised above the default 212 KB so that bursts of
  // observations from many cameras are not lost.
  std::string url = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";
  std::string observations_channel = "PLUMB_OBSERVATIONS";
  std::string calibration_channel = "PLUMB_CALIBRATION";
  std::string status_channel = "PLUMB_STATUS";
  std::string command_channel = "PLUMB_COMMAND";
};

// When collection stops by itself (all targets met, or max_instants).
struct CollectionConfig {
  int instants_per_camera = 300;  // Instants in which each camera must see the string.
  double min_coverage = 0.0;      // Fraction of each camera's image grid hit by beads, 0..1.
  int coverage_grid = 8;          // The coverage grid is coverage_grid x coverage_grid cells.
  int max_instants = 20000;       // Hard stop (memory and solve time).
  int min_beads = 3;              // An observation with fewer identified beads is not kept.
  // Keep at most one instant per interval, seconds (0 = every frame): successive frames of a slow
  // swing carry almost the same direction and only cost solve time.
  double min_instant_interval_s = 0.0;
  // Observations of different cameras within this time are one instant, seconds (below half a
  // frame period of the fastest camera).
  double sync_tolerance_s = 0.004;
  // How observations of different cameras become instants: "timestamp" (within sync_tolerance_s;
  // triggered or synchronized cameras) or "nearest" (free-running cameras, each on its own phase:
  // every observation joins the nearest frame of a reference camera).
  std::string grouping = "timestamp";
  // nearest: the frame period of the cameras, seconds; 0 = measured from the first observations.
  double frame_period_s = 0.0;
  bool auto_solve = true;      // Solve (and publish) as soon as the targets are reached.
  bool start_on_boot = false;  // Start collecting at start when no collection is to be resumed.
};

struct PublishConfig {
  double republish_period_s =
      5.0;           // The last calibration_t again, for late subscribers; 0 = never.
  int history = 20;  // Previous calibrations kept in <state>/history.
  // Files written beside calibration.json: any of opencv, ros, kalibr, colmap.
  std::vector<std::string> exports = {"opencv", "ros", "kalibr", "colmap"};
};

struct PersistenceConfig {
  int fsync_every = 256;          // fsync the observation log after this many events...
  double fsync_interval_s = 0.5;  // ...or this long after the first unsynced one.
};

// Who may command plumbd and publish observations to it (proto/README.md, "Signed messages").
struct SecurityConfig {
  // The Unix socket of `plumb ctl` (mode 0660: the file permissions are the access control).
  // "" = $RUNTIME_DIRECTORY/plumbd.sock under systemd, else /run/plumb/plumbd.sock; "none" = no
  // socket.
  std::string control_socket;
  // The HMAC-SHA256 key shared by the room's hosts and clients ("" = none); refused when group
  // or others may read it. "$CREDENTIALS_DIRECTORY/<name>" takes systemd's LoadCredential=.
  std::string key_file;
  // Closed networks only: obey command_t on the command channel / accept bead_observation_t on
  // the observations channel without a signature (a warning at start says so).
  bool allow_unsigned_commands = false;
  bool allow_unsigned_observations = false;
  double replay_window_s = 30.0;  // Signed messages older or newer than this are refused.
  int nonce_cache_size = 100000;  // Nonces remembered against replay.
};
// The control socket's path: `control_socket` resolved as described there ("" for "none").
std::string ControlSocketPath(const SecurityConfig& security);
// The channel of the signed envelopes of `channel`'s messages: `channel`_SIGNED.
std::string SignedChannel(const std::string& channel);

// The live page and its JSON (daemon/http_server.h), on the solver's host: read-only, with
// authenticated command buttons only when security.key_file is set (daemon/http_command.h).
struct HttpConfig {
  bool enabled = true;
  std::string address = "127.0.0.1";  // Listen address (0.0.0.0 = every interface).
  int port = 8470;                    // 0 = an ephemeral port (logged at start).
  int threads = 2;                    // Request threads.
  int max_request_bytes = 8192;       // Request line + headers + body; larger is refused.
  double timeout_s = 5.0;             // Read/write timeout of a connection.
};

// The HTML report written after every solve (the `plumb report` generator, tools/report/).
struct ReportConfig {
  bool enabled = true;
  // The Python with matplotlib that runs the generator ("" = $PLUMB_PYTHON, else the one plumb
  // was configured with, else python3).
  std::string python;
  // The folder of the plumb_report package ("" = $PLUMB_REPORT_DIR, else the installed
  // share/plumb/python, else the source tree).
  std::string package_dir;
  double timeout_s = 120.0;  // The generator is killed after this long (a warning).
};

// Continuous verification of the published calibration (solver/network/pose_watch.h): bumped
// cameras are flagged and their pose re-solved against the others.
struct WatchConfig {
  bool enabled = true;
  bool repair = true;  // Publish a calibration with the flagged camera's pose re-solved.
  int window_instants = 60;
  int confirm_instants = 5;
  double false_alarm_probability = 1e-9;
  double systematic_px = 0.1;
  int repair_instants = 150;
  // Role all: while not collecting, the trackers keep tracking one frame per camera per this
  // interval, seconds, for the watch (0 = they stop and the watch sees nothing).
  double track_interval_s = 0.1;
};

// Solver options that make sense to set from the daemon's config.
struct SolverConfig {
  std::string distortion = "auto";    // SetDistortionChoice() of solver/calibrate.h.
  bool fix_skew = true;               // Skew held at 0 (rectangular pixels).
  std::string robust_loss = "huber";  // none | huber | cauchy.
  double robust_loss_scale_px = 1.0;
  int max_iterations = 100;
  int num_threads = 2;
  // The time model of the network bundle: "synchronized" (every camera exposes at the instant:
  // triggered cameras, whose stamps may be host arrival times with milliseconds of jitter),
  // "continuous" (free-running or rolling-shutter cameras: each camera's clock offset and line
  // delay are estimated from the frames' stamps, solver/network/network_bundle.h) or "auto"
  // (ResolveSolverTiming below; a free wand follows the same rule).
  std::string timing = "auto";
};

struct DaemonConfig {
  std::string source;           // The file it was read from, or "<embedded default>".
  std::string name = "plumbd";  // Instance name: status_t.source, command_t.target.
  Role role = Role::kAll;
  LcmConfig lcm;
  std::string state_directory = "/var/lib/plumb";
  std::string log_level = "info";  // debug | info | warning | error.
  double status_period_s = 1.0;    // status_t rate.
  BeadString string;               // Required for the solver (and the tracker).
  std::vector<CameraConfig> cameras;
  // Backend-wide options, by backend name (Backend::Initialize).
  std::map<std::string, std::map<std::string, std::string>> backend_options;
  // The tracker section as key -> value text (validated by the tracker's own option parser).
  std::map<std::string, std::string> tracker;
  CollectionConfig collection;
  PublishConfig publish;
  PersistenceConfig persistence;
  SolverConfig solver;
  SecurityConfig security;
  HttpConfig http;
  ReportConfig report;
  WatchConfig watch;

  bool RunsCapture() const { return role != Role::kSolver; }
  bool RunsSolver() const { return role != Role::kCapture; }
};

// The time model the solve uses, "synchronized" or "continuous", with the reason in `why`.
// `solver.timing: auto` is synchronized when every camera is triggered (trigger software or
// hardware: they share the trigger's instants) and the collection groups by timestamp;
// continuous when a camera runs free or collection.grouping is nearest (free-running cameras).
// In role solver the rule reads the `trigger` of the rig's cameras in this config (free_run by
// default): give it, or set solver.timing, for triggered capture hosts.
std::string ResolveSolverTiming(const DaemonConfig& config, std::string* why = nullptr);

// The tracker options of `tracker:` (key -> value text, see solver/tracker/tracker_options_io.h)
// applied to `options`, then checked.
Status ApplyTrackerOptions(const std::map<std::string, std::string>& values,
                           tracker::TrackerOptions* options);

// The default configuration compiled into plumbd (the text of daemon/plumbd.yaml): a synthetic
// room of 8 cameras in role `all`.
const std::string& EmbeddedDefaultConfigText();

// One `--set key.path=value` override (value in YAML syntax, e.g. "300", "[0.25, 0.5]").
struct ConfigOverride {
  std::string key;
  std::string value;
};
// Parses "a.b.c=value"; kInvalidArgument when there is no '=' or the key is empty.
StatusOr<ConfigOverride> ParseConfigOverride(const std::string& text);

// Parses and validates a configuration. `source` names it in messages. Unknown keys (with the
// nearest valid one), wrong types and out-of-range values are errors
// "<source>:<line>: <key.path> <problem>" (solver/io/yaml_options.h); a value set by an override
// has no line.
StatusOr<DaemonConfig> ParseConfig(const std::string& yaml_text, const std::string& source,
                                   const std::vector<ConfigOverride>& overrides = {});
// Reads `path` ("" or "default" = the embedded default) and parses it.
StatusOr<DaemonConfig> LoadConfig(const std::string& path,
                                  const std::vector<ConfigOverride>& overrides = {});

}  // namespace plumb::plumbd
