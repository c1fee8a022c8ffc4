// SPDX-License-Identifier: Apache-2.0
// `plumb simulate`: renders a simulated capture room to a folder: PNG frames per camera, the
// exact ground truth (JSON), exact and noisy OBS.csv and the RIG.yaml of the offline contract.
// Thin wiring over solver/simulation, capture/synthetic and solver/io.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "capture/file/recording_io.h"
#include "capture/synthetic/renderer.h"
#include "capture/synthetic/room_config.h"
#include "solver/io/observations_csv.h"
#include "solver/io/rig_yaml.h"
#include "solver/math/parallel.h"
#include "solver/simulation/observation_generator.h"
#include "solver/simulation/scene.h"
#include "tools/cli.h"

namespace plumb {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr char kDescription[] =
    "plumb simulate [--room ROOM.yaml] --out DIR [options]\n\n"
    "Simulates a capture room (the embedded default room when --room is not given: 8 cameras\n"
    "of 1280x1024 around a swinging string of 4 beads) and writes to DIR:\n"
    "  <camera>/NNNNNN.png      the rendered frame of instant NNNNNN (dropped frames missing)\n"
    "  <camera>/timestamps.csv  frame,file,timestamp_ns (for the file backend / plumb track;\n"
    "                           frame: the camera's own counter, from its counter start)\n"
    "  OBS.csv                  the exact bead positions "
    "(camera,instant,bead,u,v,time_ns,hanging)\n"
    "  OBS_noisy.csv            the same with the room's observation noise/outliers/misses\n"
    "  RIG.yaml                 bead distances, string motion (free: a wand), camera ids and\n"
    "                           image sizes\n"
    "  ground_truth.json        K, dist, R/t cam_from_world, clocks (time_offset_ns: exposure\n"
    "                           phase; timestamp_bias_ns: stamp latency; clock_offset_ns =\n"
    "                           -bias: add to a stamp for the exposure centre; line_delay_ns,\n"
    "                           shutter, frame_counter_start), fixed points (a wand's: its\n"
    "                           volume's centre), hanging motions, per instant string\n"
    "                           direction, bead positions, per camera pixels and visibility\n"
    "  (rolling shutter: a bead's pixels and OBS.csv position are those at the time of the\n"
    "  rows it covers, row r exposed r x line_delay_ns after row 0, whose exposure centre the\n"
    "  timestamp stamps)";

json Matrix(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (int r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (int c = 0; c < m.cols(); ++c) {
      row.push_back(m(r, c));
    }
    rows.push_back(row);
  }
  return rows;
}

json Vector(const Eigen::VectorXd& v) {
  json a = json::array();
  for (int i = 0; i < v.size(); ++i) {
    a.push_back(v[i]);
  }
  return a;
}

// Spreads `total` instants over the hangings in proportion to their durations.
void SetTotalInstants(int total, sim::SceneOptions* scene) {
  double duration = 0.0;
  for (const sim::HangingOptions& h : scene->hangings) {
    duration += h.duration_s;
  }
  int assigned = 0;
  const int n = static_cast<int>(scene->hangings.size());
  for (int h = 0; h < n; ++h) {
    int count =
        h + 1 == n
            ? total - assigned
            : static_cast<int>(std::lround(total * scene->hangings[h].duration_s / duration));
    count = std::max(1, count);
    assigned += count;
    scene->hangings[h].duration_s = count / scene->instant_rate_hz;
  }
}

std::string FrameFileName(const sim::SimInstant& instant) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06lld.png", static_cast<long long>(instant.id.value()));
  return name;
}

int Fail(const std::string& message, int code = 1) {
  std::fprintf(stderr, "plumb simulate: %s\n", message.c_str());
  return code;
}

// The room to simulate, with the command line's replacements (seed, pixel format, instants).
struct SimulateArgs {
  std::string room = "default";
  fs::path out;
  long frames = 0;  // 0: the room's own.
  long seed = -1;   // -1: the room's own.
  std::string format;
  bool images = true;
  bool quiet = false;
};

// Parses the flags. Returns -1 to go on, else the exit status (0 for --help, 2 for a usage error).
int ParseSimulateArgs(const std::vector<std::string>& args, SimulateArgs* parsed) {
  cli::Parser parser("simulate", kDescription);
  std::string out;
  bool no_images = false;
  CLI::App& app = parser.app();
  app.add_option("--room", parsed->room,
                 "room description (see capture/synthetic/rooms/default.yaml), or default");
  app.add_option("--out", out, "output folder (created; existing files are replaced)")->required();
  app.add_option("--frames", parsed->frames,
                 "number of instants, spread over the hangings by their durations (0: the "
                 "room's own)")
      ->check(CLI::Range(0L, 10000000L));
  app.add_option("--seed", parsed->seed, "replaces the room's seed (-1: the room's own)")
      ->check(CLI::Range(-1L, std::numeric_limits<long>::max()));
  app.add_option("--format", parsed->format,
                 "pixel format of the PNGs: MONO8, MONO16, BGR8, RGB8 (stored as colour PNG), "
                 "BAYER_RGGB8 (raw mosaic); empty: the room's");
  app.add_flag("--no-images", no_images, "only the geometry (OBS, RIG, ground truth)");
  app.add_flag("--quiet", parsed->quiet, "no summary table");
  if (std::optional<int> code = parser.Parse(args)) return *code;
  parsed->out = out;
  parsed->images = !no_images;
  return -1;
}

// Loads the room and applies the command line to it. Returns -1 to go on, else the exit status.
int LoadSimulatedRoom(const SimulateArgs& args, synthetic::SyntheticRoom* room) {
  StatusOr<synthetic::SyntheticRoom> loaded = synthetic::LoadRoom(args.room);
  if (!loaded.ok()) {
    return Fail(loaded.status().ToString());
  }
  *room = std::move(loaded).value();
  if (args.seed >= 0) {
    room->scene.seed = static_cast<uint64_t>(args.seed);
    room->render.seed = static_cast<uint64_t>(args.seed);
    room->observations.seed = static_cast<uint64_t>(args.seed) + 1000;
  }
  if (!args.format.empty()) {
    StatusOr<PixelFormat> format = ParsePixelFormat(args.format);
    if (!format.ok()) {
      return Fail("--format: " + format.status().ToString(), 2);
    }
    room->render.pixel_format = *format;
  }
  if (args.images && room->render.pixel_format == PixelFormat::kYuyv) {
    return Fail(
        "YUYV frames cannot be stored as PNG; use --format MONO8, BGR8, RGB8, MONO16 or "
        "BAYER_RGGB8",
        2);
  }
  if (args.frames > 0) {
    SetTotalInstants(static_cast<int>(args.frames), &room->scene);
  }
  return -1;
}

// Creates DIR/<camera>/ and writes its timestamps.csv (the frames that are not dropped; the
// frame column is the camera's own counter).
Status WriteCameraFolders(const sim::SimulatedScene& scene,
                          const std::vector<synthetic::CameraClock>& clocks, const fs::path& out) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    return IoError("cannot create " + out.string() + ": " + ec.message());
  }
  for (int c = 0; c < scene.NumCameras(); ++c) {
    const fs::path dir = out / scene.cameras[c].info.id;
    fs::create_directories(dir, ec);
    if (ec) {
      return IoError("cannot create " + dir.string() + ": " + ec.message());
    }
    std::vector<TimestampRow> rows;
    for (const sim::SimInstant& instant : scene.instants) {
      const sim::CameraCapture& cap = instant.cameras[c];
      if (cap.dropped) {
        continue;
      }
      rows.push_back({cap.timestamp_ns,
                      instant.id.value() + static_cast<int64_t>(clocks[c].counter_start),
                      FrameFileName(instant)});
    }
    PLUMB_RETURN_IF_ERROR(WriteTimestampsCsv((dir / "timestamps.csv").string(), rows));
  }
  return Status::Ok();
}

// One camera per thread, one renderer alive per thread: its visibility (occluding bars
// included) replaces the geometric one in `scene`, then (with `images`) its frames are rendered
// and written. Returns the frames written per camera.
StatusOr<std::vector<int>> RenderCameras(const synthetic::SyntheticRoom& room, bool images,
                                         const fs::path& out, sim::SimulatedScene* scene) {
  const int num_cameras = scene->NumCameras();
  std::vector<int> written(num_cameras, 0);
  std::vector<Status> status(num_cameras);
  ParallelFor(num_cameras, ResolveNumThreads(0), [&](int c) {
    auto created = synthetic::CameraRenderer::Create(scene->cameras[c], room.scene.string,
                                                     room.scene.bead_radius_m, room.render, c);
    if (!created.ok()) {
      status[c] = created.status();
      return;
    }
    const std::unique_ptr<synthetic::CameraRenderer> renderer = std::move(created).value();
    for (sim::SimInstant& instant : scene->instants) {
      sim::CameraCapture& cap = instant.cameras[c];
      cap.beads = scene->cameras[c].line_delay_ns > 0
                      ? renderer->ProjectRolling(*scene->motion, cap.capture_time_s, cap.pose)
                      : renderer->Project(cap.pose);
    }
    if (!images) {
      return;
    }
    const fs::path dir = out / scene->cameras[c].info.id;
    for (const sim::SimInstant& instant : scene->instants) {
      const sim::CameraCapture& cap = instant.cameras[c];
      if (cap.dropped) {
        continue;
      }
      const synthetic::RenderedFrame f =
          renderer->Render(*scene->motion, cap.capture_time_s, scene->cameras[c].exposure_us,
                           static_cast<uint64_t>(instant.id.value()));
      status[c] = WriteFramePng((dir / FrameFileName(instant)).string(), f.frame);
      if (!status[c].ok()) {
        break;
      }
      ++written[c];
    }
  });
  for (const Status& s : status) {
    PLUMB_RETURN_IF_ERROR(s);
  }
  return written;
}

// The exact and the noisy observations of the simulation.
struct SimulatedObservationSets {
  sim::SimulatedObservations exact;
  sim::SimulatedObservations noisy;
};

// Makes the observations and writes OBS.csv, OBS_noisy.csv and RIG.yaml.
StatusOr<SimulatedObservationSets> WriteObservationsAndRig(const synthetic::SyntheticRoom& room,
                                                           const sim::SimulatedScene& scene,
                                                           const fs::path& out) {
  sim::ObservationOptions exact;
  exact.seed = room.observations.seed;
  SimulatedObservationSets sets;
  PLUMB_ASSIGN_OR_RETURN(sets.exact, sim::MakeObservations(scene, exact));
  PLUMB_ASSIGN_OR_RETURN(sets.noisy, sim::MakeObservations(scene, room.observations));
  ObservationsCsvWriteOptions csv;
  csv.time_ns = ObservationsCsvWriteOptions::Column::kAlways;
  csv.hanging = ObservationsCsvWriteOptions::Column::kAlways;
  PLUMB_RETURN_IF_ERROR(WriteObservationsCsv((out / "OBS.csv").string(), sets.exact.dataset, csv));
  PLUMB_RETURN_IF_ERROR(
      WriteObservationsCsv((out / "OBS_noisy.csv").string(), sets.noisy.dataset, csv));
  PLUMB_RETURN_IF_ERROR(WriteRigYaml((out / "RIG.yaml").string(), scene.MakeRig()));
  return sets;
}

json CameraTruth(const sim::SimCamera& c, const synthetic::CameraClock& clock) {
  const CameraIntrinsics& k = c.intrinsics;
  return {{"id", c.info.id},
          {"image_size", {c.info.width, c.info.height}},
          {"K", Matrix(k.K())},
          {"dist", std::vector<double>(k.dist.begin(), k.dist.end())},
          {"R_cam_from_world", Matrix(c.cam_from_world.RotationMatrix())},
          {"t_cam_from_world", Vector(c.cam_from_world.translation)},
          {"center_world", Vector(c.CenterInWorld())},
          {"frame_rate_hz", c.frame_rate_hz},
          {"exposure_us", c.exposure_us},
          {"time_offset_ns", c.time_offset_ns},
          {"timestamp_bias_ns", c.timestamp_bias_ns},
          {"clock_offset_ns", -c.timestamp_bias_ns},
          {"line_delay_ns", c.line_delay_ns},
          {"shutter", c.line_delay_ns > 0 ? "rolling" : "global"},
          {"frame_counter_start", clock.counter_start}};
}

json InstantTruth(const synthetic::SyntheticRoom& room, const sim::SimulatedScene& scene,
                  const sim::SimInstant& instant) {
  json beads = json::array();
  for (const Eigen::Vector3d& b : instant.beads_in_world) {
    beads.push_back(Vector(b));
  }
  json per_camera = json::object();
  for (int c = 0; c < scene.NumCameras(); ++c) {
    const sim::CameraCapture& cap = instant.cameras[c];
    json uv = json::array(), visible = json::array();
    for (const sim::BeadProjection& b : cap.beads) {
      uv.push_back(b.projectable ? Vector(b.uv) : json(nullptr));
      visible.push_back(b.visible());
    }
    per_camera[scene.cameras[c].info.id] = {
        {"dropped", cap.dropped},
        {"timestamp_ns", cap.timestamp_ns},
        {"capture_time_ns",
         room.scene.start_time_ns + static_cast<int64_t>(std::llround(cap.capture_time_s * 1e9))},
        {"direction_world", Vector(cap.pose.direction_world)},
        {"uv", uv},
        {"visible", visible}};
  }
  return {
      {"instant", instant.id.value()}, {"hanging", instant.hanging.value()},
      {"time_ns", instant.time_ns},    {"direction_world", Vector(instant.pose.direction_world)},
      {"beads_world", beads},          {"cameras", per_camera}};
}

// Writes DIR/ground_truth.json.
Status WriteGroundTruth(const synthetic::SyntheticRoom& room, const sim::SimulatedScene& scene,
                        const std::vector<synthetic::CameraClock>& clocks, const fs::path& out) {
  json truth;
  truth["room"] = room.source;
  truth["seed"] = room.scene.seed;
  const bool wand_first = room.scene.string.MotionOf(0) == StringMotion::kFree;
  truth["world_frame"] = std::string(wand_first ? "origin at the centre of the first wand's volume"
                                                : "origin at the first fixed point") +
                         "; +Z against gravity; +X towards camera " + scene.cameras[0].info.id +
                         "'s centre projected on the horizontal plane";
  json motions = json::array();
  for (size_t h = 0; h < room.scene.hangings.size(); ++h) {
    motions.push_back(StringMotionName(room.scene.string.MotionOf(static_cast<int64_t>(h))));
  }
  truth["hanging_motions"] = motions;
  truth["motion"] = sim::MotionModeName(room.scene.motion.mode);
  truth["string"] = {{"bead_distances_m", room.scene.string.bead_distances_m},
                     {"bead_radius_m", room.scene.bead_radius_m}};
  truth["world_from_room"] = {{"R", Matrix(scene.world_from_room.RotationMatrix())},
                              {"t", Vector(scene.world_from_room.translation)}};
  json fixed = json::array();
  for (const Eigen::Vector3d& f : scene.fixed_points_world) {
    fixed.push_back(Vector(f));
  }
  truth["fixed_points_world"] = fixed;  // A wand's: its volume's centre.
  json cameras = json::array();
  for (int c = 0; c < scene.NumCameras(); ++c) {
    cameras.push_back(CameraTruth(scene.cameras[c], clocks[c]));
  }
  truth["cameras"] = cameras;
  json instants = json::array();
  for (const sim::SimInstant& instant : scene.instants) {
    instants.push_back(InstantTruth(room, scene, instant));
  }
  truth["instants"] = instants;
  const fs::path path = out / "ground_truth.json";
  std::ofstream f(path);
  f << truth.dump(1) << "\n";
  if (!f) {
    return IoError("cannot write " + path.string());
  }
  return Status::Ok();
}

// What a calibration would get: per camera the instants where it sees at least two beads (a
// line), the beads, and the share of an 8x8 image grid they cover.
void PrintSimulateSummary(const synthetic::SyntheticRoom& room, const sim::SimulatedScene& scene,
                          const SimulatedObservationSets& obs, const std::vector<int>& written,
                          const SimulateArgs& args) {
  const int num_cameras = scene.NumCameras();
  const BeadString& string = room.scene.string;
  const std::string motion =
      !string.AnyFree()   ? sim::MotionModeName(room.scene.motion.mode)
      : string.AnyFixed() ? std::string(sim::MotionModeName(room.scene.motion.mode)) + " + wand"
                          : std::string("wand (free)");
  std::printf("room %s: %d cameras, %zu instants, %zu hanging(s), %s motion, seed %llu\n",
              room.source.c_str(), num_cameras, scene.instants.size(),
              scene.fixed_points_world.size(), motion.c_str(),
              static_cast<unsigned long long>(room.scene.seed));
  std::printf("%-10s %10s %7s %9s %7s %9s %8s\n", "camera", "image", "frames", "instants", "beads",
              "coverage", "noisy");
  std::vector<int> instants_seen(num_cameras, 0);
  for (const sim::SimInstant& instant : scene.instants) {
    for (int c = 0; c < num_cameras; ++c) {
      int n = 0;
      for (const sim::BeadProjection& b : instant.cameras[c].beads) {
        n += b.visible();
      }
      if (!instant.cameras[c].dropped && n >= 2) {
        ++instants_seen[c];
      }
    }
  }
  for (int c = 0; c < num_cameras; ++c) {
    const sim::SimCamera& cam = scene.cameras[c];
    std::vector<bool> cells(64, false);
    for (const BeadPoint& p : obs.exact.dataset.points) {
      if (p.camera.value() != c) {
        continue;
      }
      const int gx = std::clamp(static_cast<int>(8 * (p.uv.x() + 0.5) / cam.info.width), 0, 7);
      const int gy = std::clamp(static_cast<int>(8 * (p.uv.y() + 0.5) / cam.info.height), 0, 7);
      cells[gy * 8 + gx] = true;
    }
    const int covered = static_cast<int>(std::count(cells.begin(), cells.end(), true));
    const std::string size = std::to_string(cam.info.width) + "x" + std::to_string(cam.info.height);
    std::printf("%-10s %10s %7d %9d %7d %8.0f%% %8d\n", cam.info.id.c_str(), size.c_str(),
                args.images ? written[c] : 0, instants_seen[c],
                obs.exact.summary.points_per_camera[c], 100.0 * covered / 64.0,
                obs.noisy.summary.points_per_camera[c]);
  }
  std::printf(
      "would calibrate: %d cameras from %zu instants, %d bead observations (noisy: %s)\n"
      "wrote %s/{OBS.csv, OBS_noisy.csv, RIG.yaml, ground_truth.json%s}\n",
      num_cameras, scene.instants.size(), obs.exact.summary.num_points,
      obs.noisy.summary.message.c_str(), args.out.c_str(), args.images ? ", <camera>/*.png" : "");
}

// The stages: parse, load the room, simulate the scene, write the camera folders, render, write
// the observations and the rig, write the ground truth, print the summary.
int RunSimulate(const std::vector<std::string>& argv) {
  SimulateArgs args;
  if (int code = ParseSimulateArgs(argv, &args); code >= 0) {
    return code;
  }
  synthetic::SyntheticRoom room;
  if (int code = LoadSimulatedRoom(args, &room); code >= 0) {
    return code;
  }
  StatusOr<sim::SimulatedScene> simulated = sim::SimulateScene(room.scene);
  if (!simulated.ok()) {
    return Fail(room.source + ": " + simulated.status().ToString());
  }
  sim::SimulatedScene scene = std::move(simulated).value();
  const std::vector<synthetic::CameraClock> clocks = synthetic::DrawCameraClocks(room);
  synthetic::ApplyCameraClocks(clocks, &scene);
  if (Status s = WriteCameraFolders(scene, clocks, args.out); !s.ok()) {
    return Fail(s.ToString());
  }
  StatusOr<std::vector<int>> written = RenderCameras(room, args.images, args.out, &scene);
  if (!written.ok()) {
    return Fail(written.status().ToString());
  }
  StatusOr<SimulatedObservationSets> obs = WriteObservationsAndRig(room, scene, args.out);
  if (!obs.ok()) {
    return Fail(obs.status().ToString());
  }
  if (Status s = WriteGroundTruth(room, scene, clocks, args.out); !s.ok()) {
    return Fail(s.ToString());
  }
  if (!args.quiet) {
    PrintSimulateSummary(room, scene, *obs, *written, args);
  }
  return 0;
}

}  // namespace
}  // namespace plumb

PLUMB_CLI_COMMAND("simulate", "render a simulated capture room: frames, truth, OBS.csv, RIG.yaml",
                  plumb::RunSimulate);
