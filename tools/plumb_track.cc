// SPDX-License-Identifier: Apache-2.0
// `plumb track`: tracks the beads in each camera's recording (a folder of frames, opened as a
// `file` source through the backend registry) and writes the OBS.csv of the offline contract.
// Thin wiring over capture/file, solver/tracker and solver/io.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "capture/frame_source.h"
#include "solver/dataset.h"
#include "solver/io/observations_csv.h"
#include "solver/io/rig_yaml.h"
#include "solver/io/text_file.h"
#include "solver/math/parallel.h"
#include "solver/math/statistics.h"
#include "solver/tracker/tracker.h"
#include "solver/tracker/tracker_options_io.h"
#include "tools/cli.h"

namespace plumb {
namespace {

std::string Description() {
  std::string text =
      "plumb track --input CAMID=FOLDER [--input CAMID=FOLDER ...] --rig RIG.yaml\n"
      "            --out OBS.csv [options]\n\n"
      "Tracks the bead string in each camera's frames and writes OBS.csv (camera,instant,bead,\n"
      "u,v; OpenCV pixel centres). A folder is read by the file backend\n"
      "(capture/file/file_backend.h): its images (PNG and the other formats OpenCV reads; 8- or\n"
      "16-bit, grey or colour) in natural file-name order. A folder's timestamps.csv (as written\n"
      "by plumb simulate: timestamp_ns, optional frame and file columns; rules in\n"
      "capture/file/recording_io.h) gives each frame its time (time_ns column).\n"
      "Instants: with timestamps.csv in every folder, frames of different cameras are related\n"
      "through their times, never through their counters (free-running cameras count from\n"
      "anywhere): the camera with the most frames is the reference; its frames, one frame period\n"
      "apart, are the instants (a dropped frame's time keeps its instant), and each other\n"
      "camera's frame goes to the nearest instant (within half a period; one frame per camera\n"
      "and instant, a second one gets an instant of its own). Each row keeps its own frame's\n"
      "time. With no timestamps.csv in any folder the cameras are taken as synchronized: frame\n"
      "index = instant. Some folders with and some without timestamps.csv, a time that repeats\n"
      "within a camera, or a clock that jumps (the time between two frames more than 10 frame\n"
      "periods longer than their counters say) are refused, naming the camera and the frame.\n"
      "When the string is re-hung during the recording, each\n"
      "camera's tracker learns the new fixed point; the cameras' changes are merged into one\n"
      "hanging index per instant (hanging column; instants between the cameras' changes are\n"
      "left out). Tracker options come from RIG.yaml's `tracker:` section, then from the\n"
      "flags below (--tracker first, then the direct ones).";
  text += "\n\ntracker keys (--tracker KEY=VALUE):";
  for (const std::string& k : tracker::TrackerOptionKeys()) text += "\n  " + k;
  return text;
}

// The tracker flags of `plumb track`: applied after RIG.yaml's `tracker:` section, --tracker
// KEY=VALUE first, then the direct ones.
struct TrackerFlags {
  std::vector<std::string> assignments;                               // --tracker KEY=VALUE.
  std::string threshold, polarity, localization, min_area, max_area;  // Empty: not given.
  bool no_tracking = false;

  void Add(CLI::App& app) {
    app.add_option("--tracker", assignments, "any tracker option KEY=VALUE (repeatable)")
        ->allow_extra_args(false);
    app.add_option("--threshold", threshold, "detection threshold, 8-bit grey level (0 = auto)");
    app.add_option("--polarity", polarity, "bright | dark");
    app.add_option("--localization", localization, "gaussian | centroid");
    app.add_option("--min-area", min_area, "smallest bead blob, pixels");
    app.add_option("--max-area", max_area, "largest bead blob, pixels");
    app.add_flag("--no-tracking", no_tracking,
                 "detect on every whole frame (no region-of-interest tracking)");
  }
};

int Fail(const std::string& message, int code = 1) {
  std::fprintf(stderr, "plumb track: %s\n", message.c_str());
  return code;
}

// One frame of a camera's recording: its counter and time, then the instant it belongs to.
struct FrameTime {
  uint64_t sequence = 0;
  int64_t time_ns = -1;  // -1: the folder has no timestamps.csv.
  int64_t slot = 0;      // Position on the common time grid (instants; monotone per camera).
  int64_t instant = 0;   // The OBS.csv instant (the slot, or one of its own).
};

// One camera: its recording, then what its tracker made of it.
struct CameraJob {
  std::string id;
  std::string folder;
  int camera_index = -1;
  std::unique_ptr<FrameSource> source;
  // Results.
  Status status;
  std::vector<FrameTime> frames;              // Every frame read, in order.
  std::vector<BeadObservation> observations;  // In frame order.
  tracker::TrackerSummary summary;
  double seconds = 0;
  std::vector<std::string> notes;
};

// The tracker options: RIG.yaml's `tracker:` section, then the flags.
StatusOr<tracker::TrackerOptions> LoadTrackerOptions(const std::string& rig_path,
                                                     const TrackerFlags& flags) {
  tracker::TrackerOptions options;
  PLUMB_RETURN_IF_ERROR(tracker::ApplyTrackerYamlFile(rig_path, &options));
  for (const std::string& a : flags.assignments) {
    const size_t eq = a.find('=');
    if (eq == std::string::npos || eq == 0) {
      return InvalidArgument("--tracker '" + a + "' is not of the form KEY=VALUE");
    }
    PLUMB_RETURN_IF_ERROR(tracker::SetTrackerOption(a.substr(0, eq), a.substr(eq + 1), &options));
  }
  const std::pair<const char*, const std::string*> direct[] = {
      {"threshold", &flags.threshold},
      {"polarity", &flags.polarity},
      {"localization", &flags.localization},
      {"min_area_px", &flags.min_area},
      {"max_area_px", &flags.max_area}};
  for (const auto& [key, value] : direct) {
    if (!value->empty()) {
      PLUMB_RETURN_IF_ERROR(tracker::SetTrackerOption(key, *value, &options));
    }
  }
  if (flags.no_tracking) {
    options.enable_tracking = false;
  }
  PLUMB_RETURN_IF_ERROR(options.Check());
  return options;
}

// Opens every --input as a configured `file` source. Returns the exit status: 0, 2 for a
// malformed or repeated input, 1 for a camera that is not in the rig or a recording that cannot
// be opened.
int OpenInputs(const std::vector<std::string>& inputs, const Rig& rig, const std::string& rig_path,
               std::vector<CameraJob>* jobs) {
  StatusOr<std::unique_ptr<Backend>> backend = BackendRegistry::Global().Create("file");
  Status s = backend.status();
  if (s.ok()) {
    s = (*backend)->Initialize({});
  }
  if (!s.ok()) {
    return Fail(s.ToString());
  }
  for (const std::string& in : inputs) {
    const size_t eq = in.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == in.size()) {
      return Fail("--input '" + in + "' is not of the form CAMID=FOLDER", 2);
    }
    CameraJob job;
    job.id = in.substr(0, eq);
    job.folder = in.substr(eq + 1);
    job.camera_index = rig.FindCamera(job.id);
    if (job.camera_index < 0) {
      std::vector<std::string> known;
      for (const CameraInfo& c : rig.cameras) {
        known.push_back(c.id);
      }
      return Fail("camera '" + job.id + "' is not in " + rig_path +
                  " (its cameras: " + io::Join(known, ", ") + ")");
    }
    for (const CameraJob& other : *jobs) {
      if (other.id == job.id) {
        return Fail("camera '" + job.id + "' is given twice", 2);
      }
    }
    StatusOr<std::unique_ptr<FrameSource>> source = (*backend)->Open(job.id + "=" + job.folder);
    s = source.status();
    if (s.ok()) {
      job.source = std::move(source).value();
      StreamConfig config;
      config.options["untimed"] = "1";  // A folder without timestamps.csv: frame order only.
      s = job.source->Configure(config);
    }
    if (!s.ok()) {
      return Fail(s.ToString());
    }
    jobs->push_back(std::move(job));
  }
  return 0;
}

// Tracks one camera's recording, frame by frame, in the calling thread.
void TrackCamera(const BeadString& string, const tracker::TrackerOptions& options,
                 const CameraInfo& info, CameraJob* job) {
  const auto start = std::chrono::steady_clock::now();
  auto created = tracker::BeadTracker::Create(string, options);
  job->status = created.ok() ? job->source->Start() : created.status();
  if (!job->status.ok()) {
    return;
  }
  tracker::BeadTracker& t = **created;
  bool size_noted = false;
  while (true) {
    StatusOr<Frame> frame = job->source->NextFrame(std::chrono::milliseconds(0));
    if (frame.status().code() == StatusCode::kOutOfRange) {
      break;  // The end of the recording.
    }
    if (!frame.ok()) {
      job->status = frame.status();
      return;
    }
    if (!size_noted && info.width > 0 &&
        (frame->image.width != info.width || frame->image.height != info.height)) {
      job->notes.push_back("warning: camera '" + job->id + "': the frames of " + job->folder +
                           " are " + std::to_string(frame->image.width) + "x" +
                           std::to_string(frame->image.height) + " but RIG.yaml says " +
                           std::to_string(info.width) + "x" + std::to_string(info.height));
      size_noted = true;
    }
    job->frames.push_back({frame->sequence, frame->timestamp_ns});
    Status s = t.Process(*frame, &job->observations);
    if (!s.ok()) {
      job->status = s.WithContext(job->folder + " frame " + std::to_string(frame->sequence));
      return;
    }
  }
  t.Flush(&job->observations);
  job->status = job->source->Stop();
  job->summary = t.summary();
  job->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// How the frames of the cameras were related to instants.
struct InstantGrouping {
  bool by_time = false;       // False: frame index = instant (no timestamps anywhere).
  std::string reference;      // The camera whose frames are the instants.
  int64_t period_ns = 0;      // Its frame period.
  int64_t own_instants = 0;   // Frames that got an instant of their own.
  int64_t shared_frames = 0;  // Frames of the other cameras placed on a reference instant.
};

// A camera's frames run more than this many frame periods later than their counters say: the
// clock jumped.
constexpr double kClockJumpPeriods = 10.0;

// The frame period of a camera: the median time per counter step (drops are counter gaps).
// 0 with fewer than two frames.
double FramePeriodNs(const std::vector<FrameTime>& frames) {
  std::vector<double> steps;
  for (size_t i = 1; i < frames.size(); ++i) {
    const double counts = static_cast<double>(frames[i].sequence - frames[i - 1].sequence);
    steps.push_back(static_cast<double>(frames[i].time_ns - frames[i - 1].time_ns) / counts);
  }
  return steps.empty() ? 0.0 : Median(steps);
}

// Refuses a camera whose times repeat, go backwards or jump (names the camera and the frame).
Status CheckFrameTimes(const CameraJob& job, double period_ns) {
  const std::string where = "camera '" + job.id + "' (" + job.folder + ")";
  for (size_t i = 1; i < job.frames.size(); ++i) {
    const FrameTime& a = job.frames[i - 1];
    const FrameTime& b = job.frames[i];
    if (b.time_ns <= a.time_ns) {
      return InvalidArgument(
          fmt::format("{}: frame {} at {} ns {} frame {}: a camera's frame times must increase",
                      where, b.sequence, b.time_ns,
                      b.time_ns == a.time_ns ? "repeats the time of" : "is before", a.sequence));
    }
    const double late = static_cast<double>(b.time_ns - a.time_ns) -
                        static_cast<double>(b.sequence - a.sequence) * period_ns;
    if (period_ns > 0 && late > kClockJumpPeriods * period_ns) {
      return InvalidArgument(fmt::format(
          "{}: the clock jumps by {:.3f} s at frame {} (after frame {}, frame period {:.3f} ms; a "
          "gap this long without missing frame counters cannot be related to the other cameras' "
          "times: split the recording there, or give timestamps.csv a frame column when frames "
          "were lost)",
          where, late * 1e-9, b.sequence, a.sequence, period_ns * 1e-6));
    }
  }
  return Status::Ok();
}

// Gives every frame of every camera its slot and instant (see Description()).
StatusOr<InstantGrouping> AssignInstants(std::vector<CameraJob>* jobs) {
  InstantGrouping g;
  const CameraJob* timed = nullptr;
  const CameraJob* untimed = nullptr;
  for (const CameraJob& job : *jobs) {
    for (const FrameTime& f : job.frames) {
      (f.time_ns >= 0 ? timed : untimed) = &job;
    }
  }
  if (timed == nullptr) {  // Synchronized by assumption: frame index = instant.
    for (CameraJob& job : *jobs) {
      for (FrameTime& f : job.frames) {
        f.slot = f.instant = static_cast<int64_t>(f.sequence);
      }
    }
    return g;
  }
  if (untimed != nullptr) {
    return InvalidArgument("camera '" + untimed->id + "' (" + untimed->folder +
                           ") has no timestamps.csv but camera '" + timed->id +
                           "' has: frames of different cameras are related through their times; "
                           "give every folder its timestamps.csv (or none, when the cameras are "
                           "synchronized and frame index = instant)");
  }
  g.by_time = true;
  std::vector<double> periods;
  size_t reference = 0;
  for (size_t j = 0; j < jobs->size(); ++j) {
    periods.push_back(FramePeriodNs((*jobs)[j].frames));
    PLUMB_RETURN_IF_ERROR(CheckFrameTimes((*jobs)[j], periods.back()));
    if ((*jobs)[j].frames.size() > (*jobs)[reference].frames.size()) {
      reference = j;
    }
  }
  CameraJob& ref = (*jobs)[reference];
  g.reference = ref.id;
  const double period = periods[reference] > 0 ? periods[reference] : 1e9;
  g.period_ns = std::llround(period);
  // The reference's frames on the grid: one slot per period (a dropped frame keeps its slot).
  std::vector<int64_t> ref_times;
  for (size_t i = 0; i < ref.frames.size(); ++i) {
    FrameTime& f = ref.frames[i];
    f.slot = i == 0
                 ? static_cast<int64_t>(f.sequence)
                 : ref.frames[i - 1].slot +
                       std::max<int64_t>(1, std::llround((f.time_ns - ref_times.back()) / period));
    f.instant = f.slot;
    ref_times.push_back(f.time_ns);
  }
  // Every other frame: the slot nearest its time, counted from the nearest reference frame.
  auto nearest_reference = [&](int64_t t) {
    const auto it = std::lower_bound(ref_times.begin(), ref_times.end(), t);
    size_t k = static_cast<size_t>(it - ref_times.begin());
    if (k == ref_times.size() || (k > 0 && t - ref_times[k - 1] < ref_times[k] - t)) {
      --k;
    }
    return k;
  };
  std::vector<FrameTime*> own;  // Frames that lost their slot to a nearer frame of their camera.
  int64_t last_slot = ref.frames.empty() ? 0 : ref.frames.back().slot;
  for (size_t j = 0; j < jobs->size(); ++j) {
    if (j == reference) {
      continue;
    }
    std::unordered_map<int64_t, std::pair<FrameTime*, double>> holder;  // Slot -> frame, |dt|.
    for (FrameTime& f : (*jobs)[j].frames) {
      const size_t k = nearest_reference(f.time_ns);
      const double from_ref = static_cast<double>(f.time_ns - ref_times[k]);
      const int64_t steps = std::llround(from_ref / period);
      f.slot = ref.frames[k].slot + steps;
      f.instant = f.slot;
      last_slot = std::max(last_slot, f.slot);
      const double distance = std::abs(from_ref - static_cast<double>(steps) * period);
      auto [it, fresh] = holder.emplace(f.slot, std::make_pair(&f, distance));
      if (!fresh) {
        if (distance < it->second.second) {
          own.push_back(it->second.first);
          it->second = {&f, distance};
        } else {
          own.push_back(&f);
        }
      }
    }
    g.shared_frames += static_cast<int64_t>(holder.size());
  }
  // Instants of their own after every slot, in time order.
  std::sort(own.begin(), own.end(),
            [](const FrameTime* a, const FrameTime* b) { return a->time_ns < b->time_ns; });
  for (FrameTime* f : own) {
    f->instant = ++last_slot;
  }
  g.own_instants = static_cast<int64_t>(own.size());
  // Instants are non-negative: shift them when another camera started before the reference.
  int64_t first = 0;
  for (const CameraJob& job : *jobs) {
    for (const FrameTime& f : job.frames) {
      first = std::min(first, f.instant);
    }
  }
  for (CameraJob& job : *jobs) {
    for (FrameTime& f : job.frames) {
      f.instant -= first;
      f.slot -= first;
    }
  }
  return g;
}

// The bead observations of all cameras with one hanging index per instant.
struct MergedTracks {
  std::vector<BeadPoint> points;  // Unsorted.
  size_t num_changes = 0;         // Changes of hanging (hangings - 1).
  int64_t left_out = 0;           // Bead observations at instants whose cameras disagree.
};

// Every camera's hanging starts are clustered on the common time grid (starts within `window`
// slots of a cluster's first are one change); a camera's frame is after a change from its own
// start in that cluster, or from the cluster's first start when it has none there. An instant
// whose cameras disagree (between their starts of one change) is left out: OBS.csv holds one
// hanging per instant.
MergedTracks MergeHangings(const std::vector<CameraJob>& jobs, int64_t window) {
  // Each camera's frames by counter: the observations name their frame by its counter.
  std::vector<std::unordered_map<uint64_t, const FrameTime*>> frame_of(jobs.size());
  for (size_t j = 0; j < jobs.size(); ++j) {
    for (const FrameTime& f : jobs[j].frames) {
      frame_of[j][f.sequence] = &f;
    }
  }
  std::vector<std::vector<int64_t>> own_starts(jobs.size());  // Slots.
  std::vector<int64_t> starts;
  for (size_t j = 0; j < jobs.size(); ++j) {
    for (uint64_t s0 : jobs[j].summary.hanging_starts) {
      own_starts[j].push_back(frame_of[j].at(s0)->slot);
      starts.push_back(own_starts[j].back());
    }
  }
  std::sort(starts.begin(), starts.end());
  std::vector<std::pair<int64_t, int64_t>> changes;  // [first, last] start of each change.
  for (int64_t s0 : starts) {
    if (!changes.empty() && s0 <= changes.back().first + window) {
      changes.back().second = s0;
    } else {
      changes.emplace_back(s0, s0);
    }
  }
  // The hanging of each camera's observation, and the hangings seen at each instant.
  std::vector<std::vector<int>> hanging_of(jobs.size());
  std::map<int64_t, std::pair<int, int>> instant_hangings;  // Lowest and highest.
  for (size_t j = 0; j < jobs.size(); ++j) {
    std::vector<int64_t> from(changes.size());
    for (size_t k = 0; k < changes.size(); ++k) {
      from[k] = changes[k].first;
      for (int64_t s0 : own_starts[j]) {
        if (s0 >= changes[k].first && s0 <= changes[k].second) {
          from[k] = s0;
        }
      }
    }
    for (const BeadObservation& o : jobs[j].observations) {
      const FrameTime& frame = *frame_of[j].at(o.frame_sequence);
      int h = 0;
      for (int64_t f : from) {
        h += frame.slot >= f;
      }
      hanging_of[j].push_back(h);
      if (o.beads.empty()) {
        continue;
      }
      auto [it, fresh] = instant_hangings.emplace(frame.instant, std::make_pair(h, h));
      if (!fresh) {
        it->second.first = std::min(it->second.first, h);
        it->second.second = std::max(it->second.second, h);
      }
    }
  }
  MergedTracks merged;
  merged.num_changes = changes.size();
  for (size_t j = 0; j < jobs.size(); ++j) {
    const CameraJob& job = jobs[j];
    for (size_t i = 0; i < job.observations.size(); ++i) {
      const BeadObservation& o = job.observations[i];
      if (o.beads.empty()) {
        continue;
      }
      const int64_t instant = frame_of[j].at(o.frame_sequence)->instant;
      const auto& range = instant_hangings[instant];
      if (range.first != range.second) {
        merged.left_out += static_cast<int64_t>(o.beads.size());
        continue;
      }
      for (const DetectedBead& b : o.beads) {
        BeadPoint p;
        p.camera = CameraIndex(job.camera_index);
        p.instant = InstantId(instant);
        p.hanging = HangingId(hanging_of[j][i]);
        p.bead = b.bead;
        p.uv = b.uv;
        p.time_ns = o.timestamp_ns;  // The camera's own frame time, not the instant's.
        merged.points.push_back(p);
      }
    }
  }
  return merged;
}

void PrintTrackSummary(const std::vector<CameraJob>& jobs, const InstantGrouping& grouping,
                       const MergedTracks& merged, size_t points, const std::string& out) {
  std::printf("%-12s %7s %10s %8s %9s %9s %8s  %s\n", "camera", "frames", "identified", "beads",
              "frames/s", "tracked", "hangings", "fixed point image (last)");
  for (const CameraJob& job : jobs) {
    const tracker::TrackerSummary& sm = job.summary;
    char fp[64] = "not learned";
    if (sm.fixed_point_image) {
      std::snprintf(fp, sizeof(fp), "(%.1f, %.1f)", sm.fixed_point_image->x(),
                    sm.fixed_point_image->y());
    }
    std::printf("%-12s %7lld %10lld %8lld %9.0f %9lld %8zu  %s\n", job.id.c_str(),
                static_cast<long long>(sm.frames), static_cast<long long>(sm.frames_identified),
                static_cast<long long>(sm.beads_reported),
                job.seconds > 0 ? sm.frames / job.seconds : 0.0,
                static_cast<long long>(sm.frames_tracked), sm.hanging_starts.size() + 1, fp);
  }
  if (grouping.by_time) {
    std::printf(
        "instants by time: reference camera %s (frame period %.3f ms); %lld frames of the other "
        "cameras on its instants, %lld on instants of their own\n",
        grouping.reference.c_str(), grouping.period_ns * 1e-6,
        static_cast<long long>(grouping.shared_frames),
        static_cast<long long>(grouping.own_instants));
  } else if (jobs.size() > 1) {
    std::printf("instants by frame index (no timestamps.csv: the cameras taken as synchronized)\n");
  }
  if (merged.num_changes > 0) {
    std::printf("%zu hangings; %lld bead observations left out (cameras disagree there)\n",
                merged.num_changes + 1, static_cast<long long>(merged.left_out));
  }
  std::printf("wrote %zu bead observations to %s\n", points, out.c_str());
}

int RunTrack(const std::vector<std::string>& args) {
  cli::Parser parser("track", Description());
  std::vector<std::string> inputs;
  std::string rig_path;
  std::string out;
  long threads_flag = 0;
  bool quiet = false;
  TrackerFlags tracker_flags;
  CLI::App& app = parser.app();
  app.add_option("--input", inputs, "CAMID=FOLDER, one per camera (repeatable)")
      ->required()
      ->allow_extra_args(false);
  app.add_option("--rig", rig_path, "RIG.yaml")->required();
  app.add_option("--out", out, "OBS.csv to write")->required();
  tracker_flags.Add(app);
  app.add_option("--threads", threads_flag, "cameras tracked in parallel (0: the number of cores)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--quiet", quiet, "no per-camera summary");
  if (std::optional<int> code = parser.Parse(args)) return *code;
  StatusOr<Rig> rig = ReadRigYaml(rig_path);
  if (!rig.ok()) {
    return Fail(rig.status().ToString());
  }
  StatusOr<tracker::TrackerOptions> options = LoadTrackerOptions(rig_path, tracker_flags);
  if (!options.ok()) {
    return Fail(options.status().ToString());
  }
  std::vector<CameraJob> jobs;
  if (int code = OpenInputs(inputs, *rig, rig_path, &jobs); code != 0) {
    return code;
  }

  // Track, one camera per thread.
  ParallelFor(static_cast<int>(jobs.size()), ResolveNumThreads(threads_flag), [&](int j) {
    TrackCamera(rig->string, *options, rig->cameras[jobs[j].camera_index], &jobs[j]);
  });
  for (const CameraJob& job : jobs) {
    for (const std::string& n : job.notes) {
      std::fprintf(stderr, "plumb track: %s\n", n.c_str());
    }
    if (!job.status.ok()) {
      return Fail(job.status.ToString());
    }
  }

  StatusOr<InstantGrouping> grouping = AssignInstants(&jobs);
  if (!grouping.ok()) {
    return Fail(grouping.status().ToString());
  }
  MergedTracks merged = MergeHangings(jobs, options->relearn_after_frames);
  Dataset dataset;
  dataset.rig = *rig;
  dataset.points = std::move(merged.points);
  dataset.Sort();
  if (Status s = WriteObservationsCsv(out, dataset); !s.ok()) {
    return Fail(s.ToString());
  }
  if (!quiet) {
    PrintTrackSummary(jobs, *grouping, merged, dataset.points.size(), out);
  }
  return 0;
}

PLUMB_CLI_COMMAND("track", "track beads in PNG frame folders and write OBS.csv", RunTrack);

}  // namespace
}  // namespace plumb
