// SPDX-License-Identifier: Apache-2.0
// `plumb track`: tracks the beads in folders of PNG frames (one folder per camera) and writes the
// OBS.csv of the offline contract. Thin wiring over solver/tracker and solver/io.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "solver/dataset.h"
#include "solver/io/observations_csv.h"
#include "solver/io/rig_yaml.h"
#include "solver/io/text_file.h"
#include "solver/math/parallel.h"
#include "solver/tracker/tracker.h"
#include "solver/tracker/tracker_options_io.h"
#include "tools/cli.h"

namespace plumb {
namespace {

namespace fs = std::filesystem;

void PrintHelp() {
  std::printf(
      "usage: plumb track --input CAMID=FOLDER [--input CAMID=FOLDER ...] --rig RIG.yaml\n"
      "                   --out OBS.csv [options]\n\n"
      "Tracks the bead string in each camera's PNG frames (8- or 16-bit, grey or colour; frames\n"
      "in file-name order, frame index = instant) and writes OBS.csv (camera,instant,bead,u,v;\n"
      "OpenCV pixel centres). A folder's timestamps.csv (as written by plumb simulate and read\n"
      "by the file backend: timestamp_ns, optional frame and file columns) gives each frame its\n"
      "instant (frame column) and time (time_ns column). When the string is re-hung during the\n"
      "recording, each camera's tracker learns the new fixed point; the cameras' changes are\n"
      "merged into one hanging index per instant (hanging column; instants between the cameras'\n"
      "changes are left out). Tracker options come from RIG.yaml's `tracker:` section, then\n"
      "from these flags:\n"
      "  --tracker KEY=VALUE   any tracker option (repeatable; see the keys below)\n"
      "  --threshold N         detection threshold, 8-bit grey level (0 = automatic)\n"
      "  --polarity P          bright | dark\n"
      "  --localization M      gaussian | centroid\n"
      "  --min-area N          smallest bead blob, pixels\n"
      "  --max-area N          largest bead blob, pixels\n"
      "  --no-tracking         detect on every whole frame (no region-of-interest tracking)\n"
      "  --threads N           cameras tracked in parallel (default: the number of cores)\n"
      "  --quiet               no per-camera summary\n\n"
      "tracker keys:\n");
  for (const std::string& k : tracker::TrackerOptionKeys()) std::printf("  %s\n", k.c_str());
}

StatusOr<std::vector<std::string>> ListPngs(const std::string& folder) {
  std::error_code ec;
  if (!fs::exists(folder, ec)) return NotFound("input folder '" + folder + "' does not exist");
  if (!fs::is_directory(folder, ec)) {
    return InvalidArgument("input '" + folder + "' is not a folder");
  }
  std::vector<std::string> names;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    const std::string ext = it->path().extension().string();
    if (io::AsciiLower(ext) == ".png") names.push_back(it->path().filename().string());
  }
  if (ec) return IoError("cannot list folder '" + folder + "': " + ec.message());
  if (names.empty()) return NotFound("input folder '" + folder + "' holds no PNG frames");
  std::sort(names.begin(), names.end(), io::NaturalLess);
  std::vector<std::string> paths;
  for (const std::string& n : names) paths.push_back((fs::path(folder) / n).string());
  return paths;
}

// One frame file of a camera folder: its instant and (when known) its time.
struct FrameFile {
  std::string path;
  int64_t instant = 0;
  int64_t time_ns = -1;
};

// The frames of a folder in file order; instant = file index, unless <folder>/timestamps.csv
// says otherwise (header with timestamp_ns or time_ns, optional frame and file columns; rows
// without a file column follow the file order; '#' lines are comments).
StatusOr<std::vector<FrameFile>> ListFrames(const std::string& folder) {
  PLUMB_ASSIGN_OR_RETURN(std::vector<std::string> pngs, ListPngs(folder));
  std::vector<FrameFile> frames;
  for (size_t i = 0; i < pngs.size(); ++i) {
    frames.push_back({pngs[i], static_cast<int64_t>(i), -1});
  }
  const fs::path sidecar = fs::path(folder) / "timestamps.csv";
  std::error_code ec;
  if (!fs::exists(sidecar, ec)) return frames;
  std::ifstream in(sidecar);
  if (!in) return IoError("cannot read " + sidecar.string());
  std::string line;
  int line_no = 0;
  int col_time = -1, col_frame = -1, col_file = -1;
  size_t num_cols = 0;
  bool header = false;
  std::map<std::string, size_t> by_name;
  for (size_t i = 0; i < frames.size(); ++i) {
    by_name[fs::path(frames[i].path).filename().string()] = i;
  }
  size_t next_row = 0;
  std::vector<bool> seen(frames.size(), false);
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view t = io::Trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::string where = sidecar.string() + ":" + std::to_string(line_no);
    std::vector<std::string> f;
    std::string split_error;
    if (!io::SplitCsvLine(t, &f, &split_error)) return InvalidArgument(where + ": " + split_error);
    if (!header) {
      for (size_t i = 0; i < f.size(); ++i) {
        if (f[i] == "timestamp_ns" || f[i] == "time_ns") col_time = static_cast<int>(i);
        if (f[i] == "frame" || f[i] == "sequence") col_frame = static_cast<int>(i);
        if (f[i] == "file" || f[i] == "filename") col_file = static_cast<int>(i);
      }
      if (col_time < 0) {
        return InvalidArgument(where + ": the header has no timestamp_ns column");
      }
      num_cols = f.size();
      header = true;
      continue;
    }
    if (f.size() != num_cols) {
      return InvalidArgument(where + ": " + std::to_string(f.size()) + " fields, the header has " +
                             std::to_string(num_cols));
    }
    size_t index;
    if (col_file >= 0) {
      const auto it = by_name.find(fs::path(f[col_file]).filename().string());
      if (it == by_name.end()) continue;  // A frame that is not in the folder (dropped).
      index = it->second;
    } else {
      if (next_row >= frames.size()) {
        return InvalidArgument(where + ": more rows than PNG frames in " + folder);
      }
      index = next_row++;
    }
    int64_t time = -1;
    if (!f[col_time].empty() && !io::ParseInt64(f[col_time], &time)) {
      return InvalidArgument(where + ": timestamp '" + f[col_time] + "' is not an integer");
    }
    frames[index].time_ns = time;
    if (col_frame >= 0) {
      int64_t instant;
      if (!io::ParseInt64(f[col_frame], &instant) || instant < 0) {
        return InvalidArgument(where + ": frame '" + f[col_frame] +
                               "' is not a non-negative integer");
      }
      frames[index].instant = instant;
    }
    seen[index] = true;
  }
  for (size_t i = 1; i < frames.size(); ++i) {
    if (frames[i].instant <= frames[i - 1].instant) {
      return InvalidArgument(sidecar.string() + ": frame numbers of '" + frames[i - 1].path +
                             "' and '" + frames[i].path + "' are not increasing in file order");
    }
  }
  return frames;
}

// A decoded PNG as a Frame: 8-bit grey -> MONO8, 8-bit colour -> BGR8, 16-bit grey -> MONO16,
// 16-bit colour -> its grey as MONO16; alpha is dropped.
StatusOr<Frame> LoadPng(const std::string& path) {
  cv::Mat img;
  try {
    img = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return InvalidArgument("cannot read PNG '" + path + "': " + e.what());
  }
  if (img.empty()) return InvalidArgument("cannot read PNG '" + path + "' (not a valid image)");
  const int depth = img.depth();
  if (depth != CV_8U && depth != CV_16U) {
    return InvalidArgument("PNG '" + path + "' has an unsupported sample type");
  }
  cv::Mat out;
  PixelFormat format;
  const int channels = img.channels();
  try {
    if (channels == 1) {
      out = img;
    } else if (channels == 2) {
      cv::extractChannel(img, out, 0);  // Grey + alpha.
    } else if (channels == 3) {
      out = img;
    } else if (channels == 4) {
      cv::cvtColor(img, out, cv::COLOR_BGRA2BGR);
    } else {
      return InvalidArgument("PNG '" + path + "' has " + std::to_string(channels) + " channels");
    }
    if (depth == CV_16U && out.channels() == 3) cv::cvtColor(out, out, cv::COLOR_BGR2GRAY);
  } catch (const cv::Exception& e) {
    return InvalidArgument("cannot convert PNG '" + path + "': " + e.what());
  }
  if (depth == CV_8U) {
    format = out.channels() == 1 ? PixelFormat::kMono8 : PixelFormat::kBgr8;
  } else {
    format = PixelFormat::kMono16;
  }
  if (!out.isContinuous()) out = out.clone();
  const size_t bytes = out.total() * out.elemSize();
  std::vector<uint8_t> pixels(out.data, out.data + bytes);
  return Frame::FromPixels(std::move(pixels), out.cols, out.rows, format);
}

struct CameraJob {
  std::string id;
  std::string folder;
  int camera_index = -1;
  std::vector<FrameFile> files;
  // Results.
  Status status;
  std::vector<BeadObservation> observations;
  tracker::TrackerSummary summary;
  double seconds = 0;
  std::vector<std::string> notes;
};

void RunCamera(const BeadString& string, const tracker::TrackerOptions& options,
               const CameraInfo& info, CameraJob* job) {
  const auto start = std::chrono::steady_clock::now();
  auto created = tracker::BeadTracker::Create(string, options);
  if (!created.ok()) {
    job->status = created.status();
    return;
  }
  tracker::BeadTracker& t = **created;
  bool size_noted = false;
  for (size_t i = 0; i < job->files.size(); ++i) {
    const FrameFile& file = job->files[i];
    StatusOr<Frame> frame = LoadPng(file.path);
    if (!frame.ok()) {
      job->status = frame.status().WithContext("camera '" + job->id + "'");
      return;
    }
    frame->sequence = static_cast<uint64_t>(file.instant);
    frame->timestamp_ns = file.time_ns;
    frame->camera_id = job->id;
    if (!size_noted && info.width > 0 &&
        (frame->image.width != info.width || frame->image.height != info.height)) {
      job->notes.push_back("warning: camera '" + job->id + "': frame '" + file.path + "' is " +
                           std::to_string(frame->image.width) + "x" +
                           std::to_string(frame->image.height) + " but RIG.yaml says " +
                           std::to_string(info.width) + "x" + std::to_string(info.height));
      size_noted = true;
    }
    Status s = t.Process(*frame, &job->observations);
    if (!s.ok()) {
      job->status = s.WithContext(file.path);
      return;
    }
  }
  t.Flush(&job->observations);
  job->summary = t.summary();
  job->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

int RunTrack(const std::vector<std::string>& args) {
  cli::Flags flags(args,
                   {"input", "rig", "out", "tracker", "threshold", "polarity", "localization",
                    "min-area", "max-area", "threads"},
                   {"no-tracking", "quiet", "help"});
  if (flags.Has("help")) {
    PrintHelp();
    return 0;
  }
  if (!flags.ok()) {
    std::fprintf(stderr, "plumb track: %s (see plumb track --help)\n", flags.error().c_str());
    return 2;
  }
  if (!flags.positional().empty()) {
    std::fprintf(stderr, "plumb track: unexpected argument '%s'\n", flags.positional()[0].c_str());
    return 2;
  }
  if (!flags.Has("input") || !flags.Has("rig") || !flags.Has("out")) {
    std::fprintf(stderr,
                 "plumb track: --input CAMID=FOLDER, --rig RIG.yaml and --out OBS.csv are "
                 "required (see plumb track --help)\n");
    return 2;
  }
  const std::string rig_path = flags.Get("rig");
  StatusOr<Rig> rig = ReadRigYaml(rig_path);
  if (!rig.ok()) {
    std::fprintf(stderr, "plumb track: %s\n", rig.status().ToString().c_str());
    return 1;
  }
  tracker::TrackerOptions options;
  Status s = tracker::ApplyTrackerYamlFile(rig_path, &options);
  // Flags after the file.
  for (const std::string& a : flags.GetAll("tracker")) {
    const size_t eq = a.find('=');
    if (s.ok() && (eq == std::string::npos || eq == 0)) {
      s = InvalidArgument("--tracker '" + a + "' is not of the form KEY=VALUE");
    }
    if (s.ok()) s = tracker::SetTrackerOption(a.substr(0, eq), a.substr(eq + 1), &options);
  }
  const std::vector<std::pair<std::string, std::string>> direct = {{"threshold", "threshold"},
                                                                   {"polarity", "polarity"},
                                                                   {"localization", "localization"},
                                                                   {"min-area", "min_area_px"},
                                                                   {"max-area", "max_area_px"}};
  for (const auto& [flag, key] : direct) {
    if (s.ok() && flags.Has(flag)) s = tracker::SetTrackerOption(key, flags.Get(flag), &options);
  }
  if (s.ok() && flags.Has("no-tracking")) options.enable_tracking = false;
  if (s.ok()) s = options.Check();
  if (!s.ok()) {
    std::fprintf(stderr, "plumb track: %s\n", s.ToString().c_str());
    return 1;
  }
  const long threads_flag = flags.GetInt("threads", 0);
  if (!flags.ok() || threads_flag < 0) {
    std::fprintf(stderr, "plumb track: %s\n",
                 flags.ok() ? "--threads must be >= 0" : flags.error().c_str());
    return 2;
  }

  // The inputs.
  std::vector<CameraJob> jobs;
  for (const std::string& in : flags.GetAll("input")) {
    const size_t eq = in.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == in.size()) {
      std::fprintf(stderr, "plumb track: --input '%s' is not of the form CAMID=FOLDER\n",
                   in.c_str());
      return 2;
    }
    CameraJob job;
    job.id = in.substr(0, eq);
    job.folder = in.substr(eq + 1);
    job.camera_index = rig->FindCamera(job.id);
    if (job.camera_index < 0) {
      std::string known;
      for (const CameraInfo& c : rig->cameras) known += (known.empty() ? "" : ", ") + c.id;
      std::fprintf(stderr, "plumb track: camera '%s' is not in %s (its cameras: %s)\n",
                   job.id.c_str(), rig_path.c_str(), known.c_str());
      return 1;
    }
    for (const CameraJob& other : jobs) {
      if (other.id == job.id) {
        std::fprintf(stderr, "plumb track: camera '%s' is given twice\n", job.id.c_str());
        return 2;
      }
    }
    StatusOr<std::vector<FrameFile>> files = ListFrames(job.folder);
    if (!files.ok()) {
      std::fprintf(stderr, "plumb track: camera '%s': %s\n", job.id.c_str(),
                   files.status().ToString().c_str());
      return 1;
    }
    job.files = std::move(*files);
    jobs.push_back(std::move(job));
  }

  // Track, one camera per thread.
  ParallelFor(static_cast<int>(jobs.size()), ResolveNumThreads(threads_flag), [&](int j) {
    RunCamera(rig->string, options, rig->cameras[jobs[j].camera_index], &jobs[j]);
  });

  for (const CameraJob& job : jobs) {
    for (const std::string& n : job.notes) std::fprintf(stderr, "plumb track: %s\n", n.c_str());
    if (!job.status.ok()) {
      std::fprintf(stderr, "plumb track: %s\n", job.status.ToString().c_str());
      return 1;
    }
  }
  // One hanging index per instant across cameras. Every camera's hanging starts are clustered
  // (starts within relearn_after_frames instants of a cluster's first are one change); a camera's
  // frame is after a change from its own start in that cluster, or from the cluster's first start
  // when it has none there. An instant whose cameras disagree (between their starts of one
  // change) is left out: OBS.csv holds one hanging per instant.
  std::vector<uint64_t> starts;
  for (const CameraJob& job : jobs) {
    starts.insert(starts.end(), job.summary.hanging_starts.begin(),
                  job.summary.hanging_starts.end());
  }
  std::sort(starts.begin(), starts.end());
  std::vector<std::pair<uint64_t, uint64_t>> changes;  // [first, last] start of each change.
  for (uint64_t s0 : starts) {
    if (!changes.empty() &&
        s0 <= changes.back().first + static_cast<uint64_t>(options.relearn_after_frames)) {
      changes.back().second = s0;
    } else {
      changes.emplace_back(s0, s0);
    }
  }
  // The hanging of each camera's observation, and the hangings seen at each instant.
  std::vector<std::vector<int>> hanging_of(jobs.size());
  std::map<uint64_t, std::pair<int, int>> instant_hangings;  // Lowest and highest.
  for (size_t j = 0; j < jobs.size(); ++j) {
    const std::vector<uint64_t>& own = jobs[j].summary.hanging_starts;
    std::vector<uint64_t> from(changes.size());
    for (size_t k = 0; k < changes.size(); ++k) {
      from[k] = changes[k].first;
      for (uint64_t s0 : own) {
        if (s0 >= changes[k].first && s0 <= changes[k].second) from[k] = s0;
      }
    }
    for (const BeadObservation& o : jobs[j].observations) {
      int h = 0;
      for (uint64_t f : from) h += o.frame_sequence >= f;
      hanging_of[j].push_back(h);
      if (o.beads.empty()) continue;
      auto [it, fresh] = instant_hangings.emplace(o.frame_sequence, std::make_pair(h, h));
      if (!fresh) {
        it->second.first = std::min(it->second.first, h);
        it->second.second = std::max(it->second.second, h);
      }
    }
  }
  int64_t left_out = 0;
  Dataset dataset;
  dataset.rig = *rig;
  for (size_t j = 0; j < jobs.size(); ++j) {
    const CameraJob& job = jobs[j];
    for (size_t i = 0; i < job.observations.size(); ++i) {
      const BeadObservation& o = job.observations[i];
      if (o.beads.empty()) continue;
      const auto& range = instant_hangings[o.frame_sequence];
      if (range.first != range.second) {
        left_out += static_cast<int64_t>(o.beads.size());
        continue;
      }
      for (const DetectedBead& b : o.beads) {
        BeadPoint p;
        p.camera = CameraIndex(job.camera_index);
        p.instant = InstantId(static_cast<int64_t>(o.frame_sequence));
        p.hanging = HangingId(hanging_of[j][i]);
        p.bead = b.bead;
        p.uv = b.uv;
        p.time_ns = o.timestamp_ns;
        dataset.points.push_back(p);
      }
    }
  }
  dataset.Sort();
  s = WriteObservationsCsv(flags.Get("out"), dataset);
  if (!s.ok()) {
    std::fprintf(stderr, "plumb track: %s\n", s.ToString().c_str());
    return 1;
  }
  if (!flags.Has("quiet")) {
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
    if (!changes.empty()) {
      std::printf("%zu hangings; %lld bead observations left out (cameras disagree there)\n",
                  changes.size() + 1, static_cast<long long>(left_out));
    }
    std::printf("wrote %zu bead observations to %s\n", dataset.points.size(),
                flags.Get("out").c_str());
  }
  return 0;
}

PLUMB_CLI_COMMAND("track", "track beads in PNG frame folders and write OBS.csv", RunTrack);

}  // namespace
}  // namespace plumb
