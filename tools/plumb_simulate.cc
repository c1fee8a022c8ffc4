// SPDX-License-Identifier: Apache-2.0
// `plumb simulate`: renders a simulated capture room to a folder: PNG frames per camera, the
// exact ground truth (JSON), exact and noisy OBS.csv and the RIG.yaml of the offline contract.
// Thin wiring over solver/simulation, capture/synthetic and solver/io.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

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

void PrintHelp() {
  std::printf(
      "usage: plumb simulate [--room ROOM.yaml] --out DIR [--frames N] [--seed S]\n"
      "                      [--format F] [--no-images] [--quiet]\n\n"
      "Simulates a capture room (the embedded default room when --room is not given: 8 cameras\n"
      "of 1280x1024 around a swinging string of 4 beads) and writes to DIR:\n"
      "  <camera>/NNNNNN.png      the rendered frame of instant NNNNNN (dropped frames missing)\n"
      "  <camera>/timestamps.csv  frame,file,timestamp_ns (for the file backend / plumb track)\n"
      "  OBS.csv                  the exact bead positions "
      "(camera,instant,bead,u,v,time_ns,hanging)\n"
      "  OBS_noisy.csv            the same with the room's observation noise/outliers/misses\n"
      "  RIG.yaml                 bead distances, camera ids and image sizes\n"
      "  ground_truth.json        K, dist, R/t cam_from_world, fixed points, per instant string\n"
      "                           direction, bead positions, per camera pixels and visibility\n"
      "flags:\n"
      "  --room ROOM.yaml  room description (see capture/synthetic/rooms/default.yaml)\n"
      "  --out DIR         output folder (created; existing files are replaced)\n"
      "  --frames N        number of instants (spread over the hangings by their durations)\n"
      "  --seed S          replaces the room's seed\n"
      "  --format F        pixel format of the PNGs: MONO8, MONO16, BGR8, RGB8 (stored as\n"
      "                    colour PNG), BAYER_RGGB8 (raw mosaic); default: the room's\n"
      "  --no-images       only the geometry (OBS, RIG, ground truth)\n"
      "  --quiet           no summary table\n");
}

json Matrix(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (int r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (int c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

json Vector(const Eigen::VectorXd& v) {
  json a = json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

// Spreads `total` instants over the hangings in proportion to their durations.
void SetTotalInstants(int total, sim::SceneOptions* scene) {
  double duration = 0.0;
  for (const sim::HangingOptions& h : scene->hangings) duration += h.duration_s;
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

Status WritePng(const std::string& path, const Frame& frame) {
  const ImageView& im = frame.image;
  cv::Mat mat;
  switch (im.format) {
    case PixelFormat::kMono8:
    case PixelFormat::kBayerRggb8:
      mat = cv::Mat(im.height, im.width, CV_8UC1, const_cast<uint8_t*>(im.data), im.stride_bytes);
      break;
    case PixelFormat::kMono16:
      mat = cv::Mat(im.height, im.width, CV_16UC1, const_cast<uint8_t*>(im.data), im.stride_bytes);
      break;
    case PixelFormat::kBgr8:
      mat = cv::Mat(im.height, im.width, CV_8UC3, const_cast<uint8_t*>(im.data), im.stride_bytes);
      break;
    case PixelFormat::kRgb8: {
      const cv::Mat rgb(im.height, im.width, CV_8UC3, const_cast<uint8_t*>(im.data),
                        im.stride_bytes);
      cv::cvtColor(rgb, mat, cv::COLOR_RGB2BGR);
      break;
    }
    case PixelFormat::kYuyv:
      return InvalidArgument("YUYV frames cannot be stored as PNG");
  }
  try {
    if (!cv::imwrite(path, mat, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
      return IoError(path + ": cannot write the PNG");
    }
  } catch (const cv::Exception& e) {
    return IoError(path + ": " + e.what());
  }
  return Status::Ok();
}

struct CameraOutput {
  int frames_written = 0;
  Status status;
};

int RunSimulate(const std::vector<std::string>& args) {
  cli::Flags flags(args, {"room", "out", "frames", "seed", "format"},
                   {"no-images", "quiet", "help"});
  if (flags.Has("help")) {
    PrintHelp();
    return 0;
  }
  if (!flags.ok()) {
    std::fprintf(stderr, "plumb simulate: %s (see --help)\n", flags.error().c_str());
    return 2;
  }
  if (!flags.Has("out")) {
    std::fprintf(stderr, "plumb simulate: --out DIR is required (see --help)\n");
    return 2;
  }
  const long frames = flags.GetInt("frames", 0);
  const long seed = flags.GetInt("seed", -1);
  if (!flags.ok()) {
    std::fprintf(stderr, "plumb simulate: %s\n", flags.error().c_str());
    return 2;
  }
  if (flags.Has("frames") && (frames < 1 || frames > 10000000)) {
    std::fprintf(stderr, "plumb simulate: --frames must be a positive number of instants\n");
    return 2;
  }
  if (flags.Has("seed") && seed < 0) {
    std::fprintf(stderr, "plumb simulate: --seed must be >= 0\n");
    return 2;
  }
  StatusOr<synthetic::SyntheticRoom> loaded = synthetic::LoadRoom(flags.Get("room", "default"));
  if (!loaded.ok()) {
    std::fprintf(stderr, "plumb simulate: %s\n", loaded.status().ToString().c_str());
    return 1;
  }
  synthetic::SyntheticRoom room = std::move(loaded).value();
  if (flags.Has("seed")) {
    room.scene.seed = static_cast<uint64_t>(seed);
    room.render.seed = static_cast<uint64_t>(seed);
    room.observations.seed = static_cast<uint64_t>(seed) + 1000;
  }
  if (flags.Has("format")) {
    StatusOr<PixelFormat> format = ParsePixelFormat(flags.Get("format"));
    if (!format.ok()) {
      std::fprintf(stderr, "plumb simulate: --format: %s\n", format.status().ToString().c_str());
      return 2;
    }
    room.render.pixel_format = *format;
  }
  const bool images = !flags.Has("no-images");
  if (images && room.render.pixel_format == PixelFormat::kYuyv) {
    std::fprintf(stderr,
                 "plumb simulate: YUYV frames cannot be stored as PNG; use --format MONO8, "
                 "BGR8, RGB8, MONO16 or BAYER_RGGB8\n");
    return 2;
  }
  if (frames > 0) SetTotalInstants(static_cast<int>(frames), &room.scene);

  StatusOr<sim::SimulatedScene> simulated = sim::SimulateScene(room.scene);
  if (!simulated.ok()) {
    std::fprintf(stderr, "plumb simulate: %s: %s\n", room.source.c_str(),
                 simulated.status().ToString().c_str());
    return 1;
  }
  sim::SimulatedScene scene = std::move(simulated).value();
  const int num_cameras = scene.NumCameras();

  const fs::path out = flags.Get("out");
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    std::fprintf(stderr, "plumb simulate: cannot create %s: %s\n", out.c_str(),
                 ec.message().c_str());
    return 1;
  }

  // Frames, one camera per thread.
  std::vector<CameraOutput> outputs(num_cameras);
  for (int c = 0; c < num_cameras; ++c) {
    const fs::path dir = out / scene.cameras[c].info.id;
    fs::create_directories(dir, ec);
    if (ec) {
      std::fprintf(stderr, "plumb simulate: cannot create %s: %s\n", dir.c_str(),
                   ec.message().c_str());
      return 1;
    }
    std::ofstream stamps(dir / "timestamps.csv");
    stamps << "frame,file,timestamp_ns\n";
    for (const sim::SimInstant& instant : scene.instants) {
      const sim::CameraCapture& cap = instant.cameras[c];
      if (cap.dropped) continue;
      char name[32];
      std::snprintf(name, sizeof(name), "%06lld.png", static_cast<long long>(instant.id.value()));
      stamps << instant.id.value() << "," << name << "," << cap.timestamp_ns << "\n";
    }
    if (!stamps) {
      std::fprintf(stderr, "plumb simulate: cannot write %s\n", (dir / "timestamps.csv").c_str());
      return 1;
    }
  }
  // One camera per thread, one renderer alive per thread: its visibility (occluding bars
  // included) replaces the geometric one, then its frames are rendered and written.
  ParallelFor(num_cameras, ResolveNumThreads(0), [&](int c) {
    auto created = synthetic::CameraRenderer::Create(scene.cameras[c], room.scene.string,
                                                     room.scene.bead_radius_m, room.render, c);
    if (!created.ok()) {
      outputs[c].status = created.status();
      return;
    }
    const std::unique_ptr<synthetic::CameraRenderer> renderer = std::move(created).value();
    for (sim::SimInstant& instant : scene.instants) {
      instant.cameras[c].beads = renderer->Project(instant.cameras[c].pose);
    }
    if (!images) return;
    const fs::path dir = out / scene.cameras[c].info.id;
    for (const sim::SimInstant& instant : scene.instants) {
      const sim::CameraCapture& cap = instant.cameras[c];
      if (cap.dropped) continue;
      const synthetic::RenderedFrame f =
          renderer->Render(*scene.motion, cap.capture_time_s, scene.cameras[c].exposure_us,
                           static_cast<uint64_t>(instant.id.value()));
      char name[32];
      std::snprintf(name, sizeof(name), "%06lld.png", static_cast<long long>(instant.id.value()));
      Status s = WritePng((dir / name).string(), f.frame);
      if (!s.ok()) {
        outputs[c].status = s;
        break;
      }
      ++outputs[c].frames_written;
    }
  });
  for (const CameraOutput& o : outputs) {
    if (!o.status.ok()) {
      std::fprintf(stderr, "plumb simulate: %s\n", o.status.ToString().c_str());
      return 1;
    }
  }

  // Observations and rig.
  sim::ObservationOptions exact;
  exact.seed = room.observations.seed;
  StatusOr<sim::SimulatedObservations> exact_obs = sim::MakeObservations(scene, exact);
  StatusOr<sim::SimulatedObservations> noisy_obs = sim::MakeObservations(scene, room.observations);
  if (!exact_obs.ok() || !noisy_obs.ok()) {
    std::fprintf(stderr, "plumb simulate: %s\n",
                 (exact_obs.ok() ? noisy_obs.status() : exact_obs.status()).ToString().c_str());
    return 1;
  }
  ObservationsCsvWriteOptions csv;
  csv.time_ns = ObservationsCsvWriteOptions::Column::kAlways;
  csv.hanging = ObservationsCsvWriteOptions::Column::kAlways;
  for (Status s : {WriteObservationsCsv((out / "OBS.csv").string(), exact_obs->dataset, csv),
                   WriteObservationsCsv((out / "OBS_noisy.csv").string(), noisy_obs->dataset, csv),
                   WriteRigYaml((out / "RIG.yaml").string(), scene.MakeRig())}) {
    if (!s.ok()) {
      std::fprintf(stderr, "plumb simulate: %s\n", s.ToString().c_str());
      return 1;
    }
  }

  // Ground truth.
  json truth;
  truth["room"] = room.source;
  truth["seed"] = room.scene.seed;
  truth["world_frame"] = "origin at the first fixed point; +Z against gravity; +X towards camera " +
                         scene.cameras[0].info.id + "'s centre projected on the horizontal plane";
  truth["motion"] = sim::MotionModeName(room.scene.motion.mode);
  truth["string"] = {{"bead_distances_m", room.scene.string.bead_distances_m},
                     {"bead_radius_m", room.scene.bead_radius_m}};
  truth["world_from_room"] = {{"R", Matrix(scene.world_from_room.RotationMatrix())},
                              {"t", Vector(scene.world_from_room.translation)}};
  json fixed = json::array();
  for (const Eigen::Vector3d& f : scene.fixed_points_world) fixed.push_back(Vector(f));
  truth["fixed_points_world"] = fixed;
  json cameras = json::array();
  for (const sim::SimCamera& c : scene.cameras) {
    const CameraIntrinsics& k = c.intrinsics;
    cameras.push_back({{"id", c.info.id},
                       {"image_size", {c.info.width, c.info.height}},
                       {"K", Matrix(k.K())},
                       {"dist", std::vector<double>(k.dist.begin(), k.dist.end())},
                       {"R_cam_from_world", Matrix(c.cam_from_world.RotationMatrix())},
                       {"t_cam_from_world", Vector(c.cam_from_world.translation)},
                       {"center_world", Vector(c.CenterInWorld())},
                       {"frame_rate_hz", c.frame_rate_hz},
                       {"exposure_us", c.exposure_us},
                       {"time_offset_ns", c.time_offset_ns},
                       {"timestamp_bias_ns", c.timestamp_bias_ns}});
  }
  truth["cameras"] = cameras;
  json instants = json::array();
  for (const sim::SimInstant& instant : scene.instants) {
    json beads = json::array();
    for (const Eigen::Vector3d& b : instant.beads_in_world) beads.push_back(Vector(b));
    json per_camera = json::object();
    for (int c = 0; c < num_cameras; ++c) {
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
    instants.push_back({{"instant", instant.id.value()},
                        {"hanging", instant.hanging.value()},
                        {"time_ns", instant.time_ns},
                        {"direction_world", Vector(instant.pose.direction_world)},
                        {"beads_world", beads},
                        {"cameras", per_camera}});
  }
  truth["instants"] = instants;
  {
    std::ofstream f(out / "ground_truth.json");
    f << truth.dump(1) << "\n";
    if (!f) {
      std::fprintf(stderr, "plumb simulate: cannot write %s\n",
                   (out / "ground_truth.json").c_str());
      return 1;
    }
  }

  if (!flags.Has("quiet")) {
    // What a calibration would get: per camera the instants where it sees at least two beads
    // (a line), the beads, and the share of an 8x8 image grid they cover.
    std::printf("room %s: %d cameras, %zu instants, %zu hanging(s), %s motion, seed %llu\n",
                room.source.c_str(), num_cameras, scene.instants.size(),
                scene.fixed_points_world.size(), sim::MotionModeName(room.scene.motion.mode),
                static_cast<unsigned long long>(room.scene.seed));
    std::printf("%-10s %10s %7s %9s %7s %9s %8s\n", "camera", "image", "frames", "instants",
                "beads", "coverage", "noisy");
    std::vector<int> instants_seen(num_cameras, 0);
    for (const sim::SimInstant& instant : scene.instants) {
      for (int c = 0; c < num_cameras; ++c) {
        int n = 0;
        for (const sim::BeadProjection& b : instant.cameras[c].beads) n += b.visible();
        if (!instant.cameras[c].dropped && n >= 2) ++instants_seen[c];
      }
    }
    for (int c = 0; c < num_cameras; ++c) {
      const sim::SimCamera& cam = scene.cameras[c];
      std::vector<bool> cells(64, false);
      for (const BeadPoint& p : exact_obs->dataset.points) {
        if (p.camera.value() != c) continue;
        const int gx = std::clamp(static_cast<int>(8 * (p.uv.x() + 0.5) / cam.info.width), 0, 7);
        const int gy = std::clamp(static_cast<int>(8 * (p.uv.y() + 0.5) / cam.info.height), 0, 7);
        cells[gy * 8 + gx] = true;
      }
      const int covered = static_cast<int>(std::count(cells.begin(), cells.end(), true));
      const std::string size =
          std::to_string(cam.info.width) + "x" + std::to_string(cam.info.height);
      std::printf("%-10s %10s %7d %9d %7d %8.0f%% %8d\n", cam.info.id.c_str(), size.c_str(),
                  images ? outputs[c].frames_written : 0, instants_seen[c],
                  exact_obs->summary.points_per_camera[c], 100.0 * covered / 64.0,
                  noisy_obs->summary.points_per_camera[c]);
    }
    std::printf(
        "would calibrate: %d cameras from %zu instants, %d bead observations (noisy: %s)\n"
        "wrote %s/{OBS.csv, OBS_noisy.csv, RIG.yaml, ground_truth.json%s}\n",
        num_cameras, scene.instants.size(), exact_obs->summary.num_points,
        noisy_obs->summary.message.c_str(), out.c_str(), images ? ", <camera>/*.png" : "");
  }
  return 0;
}

}  // namespace
}  // namespace plumb

PLUMB_CLI_COMMAND("simulate", "render a simulated capture room: frames, truth, OBS.csv, RIG.yaml",
                  plumb::RunSimulate);
