// SPDX-License-Identifier: Apache-2.0
// Bead tracker numbers on frames of the synthetic renderer (the default 8-camera room,
// 1280x1024 MONO8, distractors and occluders):
//  - full-frame detection throughput (Mpx/s, one core) beside an OpenCV baseline
//    (threshold + connectedComponentsWithStats + centroid) on the same frames;
//  - tracking (ROI) frames per second on one camera's sequence;
//  - accuracy: RMS centre error against the renderer's truth at three noise levels, for both
//    localisers (printed table, before the benchmarks);
//  - identification over 10 000 frames (1250 instants x 8 cameras): wrong indices and the
//    missed-bead rate (printed table).
// Run: build/tests/tracker_benchmark [--quick] [benchmark flags].
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "capture/synthetic/renderer.h"
#include "solver/simulation/scene.h"
#include "solver/tracker/tracker.h"

namespace plumb {
namespace {

using tracker::BeadTracker;
using tracker::TrackerOptions;

struct Rendered {
  Frame frame;
  std::vector<sim::BeadProjection> truth;
};

struct Room {
  sim::SimulatedScene scene;
  std::vector<std::unique_ptr<synthetic::CameraRenderer>> renderers;
};

synthetic::RenderOptions StandardRender(double noise) {
  synthetic::RenderOptions o;
  o.read_noise_dn = noise;
  o.distractor_count = 3;
  o.occluder_count = 1;
  return o;
}

Room MakeRoom(const synthetic::RenderOptions& render) {
  Room room;
  sim::SceneOptions so;
  so.hangings.front().duration_s = 1e6;
  StatusOr<sim::SimulatedScene> scene = sim::BuildScene(so);
  if (!scene.ok()) {
    std::fprintf(stderr, "scene: %s\n", scene.status().ToString().c_str());
    std::exit(1);
  }
  room.scene = std::move(*scene);
  for (int i = 0; i < room.scene.NumCameras(); ++i) {
    auto r = synthetic::CameraRenderer::Create(room.scene.cameras[i], room.scene.options.string,
                                               room.scene.options.bead_radius_m, render, i);
    if (!r.ok()) {
      std::fprintf(stderr, "renderer: %s\n", r.status().ToString().c_str());
      std::exit(1);
    }
    room.renderers.push_back(std::move(*r));
  }
  return room;
}

Rendered RenderFrame(const Room& room, int camera, int index) {
  const double t = index / room.scene.options.room.frame_rate_hz;
  synthetic::RenderedFrame rf = room.renderers[camera]->Render(
      *room.scene.motion, t, room.scene.options.room.exposure_us, static_cast<uint64_t>(index));
  rf.frame.sequence = static_cast<uint64_t>(index);
  rf.frame.camera_id = room.scene.cameras[camera].info.id;
  return Rendered{std::move(rf.frame), std::move(rf.beads)};
}

// The same frames for every detection row: 24 frames of camera 0.
const std::vector<Rendered>& DetectionFrames() {
  static const std::vector<Rendered> kFrames = [] {
    const Room room = MakeRoom(StandardRender(2.0));
    std::vector<Rendered> out;
    out.reserve(24);
    for (int i = 0; i < 24; ++i) out.push_back(RenderFrame(room, 0, 7 * i));
    return out;
  }();
  return kFrames;
}

double Pixels(const Frame& f) { return static_cast<double>(f.image.width) * f.image.height; }

// BM_ is Google Benchmark's convention, and the function name is the benchmark's name in its
// results (ARCHITECTURE.md quotes them).
// NOLINTNEXTLINE(readability-identifier-naming)
void BM_Detect_OpenCvBaseline(benchmark::State& state) {
  const auto& frames = DetectionFrames();
  size_t i = 0;
  double px = 0;
  cv::Mat bin, labels, stats, centroids;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark loop.
    const Frame& f = frames[i++ % frames.size()].frame;
    const cv::Mat img(f.image.height, f.image.width, CV_8UC1, const_cast<uint8_t*>(f.image.data),
                      f.image.stride_bytes);
    cv::threshold(img, bin, 64, 255, cv::THRESH_BINARY);
    const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
    benchmark::DoNotOptimize(n);
    px += Pixels(f);
  }
  state.counters["Mpx/s"] = benchmark::Counter(px / 1e6, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Detect_OpenCvBaseline)->Unit(benchmark::kMillisecond);

// Threshold (automatic) + row scan + connected components + centroid + filters.
// BM_ is Google Benchmark's convention, and the function name is the benchmark's name in its
// results (ARCHITECTURE.md quotes them).
// NOLINTNEXTLINE(readability-identifier-naming)
void BM_Detect_PlumbBlobs(benchmark::State& state, const char* scanner) {
  if (!tracker::SetRowScanner(scanner)) {
    state.SkipWithError("scanner not available on this CPU");
    return;
  }
  const auto& frames = DetectionFrames();
  tracker::BlobDetector det;
  std::vector<tracker::Blob> blobs;
  std::vector<uint8_t> buffer;
  size_t i = 0;
  double px = 0;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark loop.
    const Frame& f = frames[i++ % frames.size()].frame;
    const tracker::Plane p = *tracker::MakeScorePlane(f.image, {}, &buffer);
    const int t = tracker::ThresholdFor(p, tracker::EstimateBackground(p), det.options());
    benchmark::DoNotOptimize(det.Detect(p, tracker::Rect::Of(p), t, &blobs).ok());
    px += Pixels(f);
  }
  state.counters["Mpx/s"] = benchmark::Counter(px / 1e6, benchmark::Counter::kIsRate);
  state.counters["blobs"] = static_cast<double>(blobs.size());
  tracker::SetRowScanner(__builtin_cpu_supports("avx2") ? "avx2" : "sse2");
}
BENCHMARK_CAPTURE(BM_Detect_PlumbBlobs, avx2, "avx2")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Detect_PlumbBlobs, sse2, "sse2")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Detect_PlumbBlobs, scalar, "scalar")->Unit(benchmark::kMillisecond);

// Everything the tracker does on a full frame before identification: blobs + subpixel.
// BM_ is Google Benchmark's convention, and the function name is the benchmark's name in its
// results (ARCHITECTURE.md quotes them).
// NOLINTNEXTLINE(readability-identifier-naming)
void BM_Detect_PlumbCandidates(benchmark::State& state, tracker::LocalizationMethod method) {
  const auto& frames = DetectionFrames();
  TrackerOptions o;
  o.localizer.method = method;
  tracker::FrameDetector det(o);
  size_t i = 0;
  double px = 0;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark loop.
    const Frame& f = frames[i++ % frames.size()].frame;
    benchmark::DoNotOptimize(det.Detect(f.image).ok());
    px += Pixels(f);
  }
  state.counters["Mpx/s"] = benchmark::Counter(px / 1e6, benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(BM_Detect_PlumbCandidates, centroid, tracker::LocalizationMethod::kCentroid)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Detect_PlumbCandidates, gaussian, tracker::LocalizationMethod::kGaussianFit)
    ->Unit(benchmark::kMillisecond);

// Tracking mode: one camera's sequence played forwards then backwards (time reversal keeps the
// motion continuous), after a warm-up that learns the fixed point.
const std::vector<Rendered>& TrackingFrames() {
  static const std::vector<Rendered> kFrames = [] {
    const Room room = MakeRoom(StandardRender(2.0));
    std::vector<Rendered> out;
    out.reserve(150);
    for (int i = 0; i < 150; ++i) out.push_back(RenderFrame(room, 0, i));
    return out;
  }();
  return kFrames;
}

// BM_ is Google Benchmark's convention, and the function name is the benchmark's name in its
// results (ARCHITECTURE.md quotes them).
// NOLINTNEXTLINE(readability-identifier-naming)
void BM_Track(benchmark::State& state, tracker::LocalizationMethod method, bool roi) {
  const auto& frames = TrackingFrames();
  TrackerOptions o;
  o.localizer.method = method;
  o.enable_tracking = roi;
  auto t = BeadTracker::Create(sim::SimulatedScene{}.options.string, o);
  std::vector<BeadObservation> out;
  const int n = static_cast<int>(frames.size());
  if (n == 0) {  // Never (TrackingFrames has 150); k % (2 * n) below needs it.
    state.SkipWithError("no frames");
    return;
  }
  for (int i = 0; i < n; ++i) (void)(*t)->Process(frames[i].frame, &out);
  int64_t k = 0;
  int64_t beads = 0;
  const int64_t tracked0 = (*t)->summary().frames_tracked;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark loop.
    const int64_t phase = k % (2 * n);
    const int idx = static_cast<int>(phase < n ? n - 1 - phase : phase - n);
    out.clear();
    (void)(*t)->Process(frames[idx].frame, &out);
    for (const BeadObservation& ob : out) beads += static_cast<int64_t>(ob.beads.size());
    ++k;
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(k), benchmark::Counter::kIsRate);
  state.counters["tracked%"] = 100.0 *
                               static_cast<double>((*t)->summary().frames_tracked - tracked0) /
                               std::max<int64_t>(k, 1);
  state.counters["beads/frame"] = static_cast<double>(beads) / std::max<int64_t>(k, 1);
}
BENCHMARK_CAPTURE(BM_Track, roi_centroid, tracker::LocalizationMethod::kCentroid, true);
BENCHMARK_CAPTURE(BM_Track, roi_gaussian, tracker::LocalizationMethod::kGaussianFit, true);
BENCHMARK_CAPTURE(BM_Track, full_frame_gaussian, tracker::LocalizationMethod::kGaussianFit, false)
    ->Unit(benchmark::kMillisecond);

struct Tally {
  int64_t frames = 0, expected = 0, reported = 0, wrong = 0, missed = 0;
  // Visible beads whose disk is clear of every occluder edge (the renderer's visibility only
  // looks at the centre), and how many of them were missed.
  int64_t clear = 0, clear_missed = 0;
  // Where the clear misses are: frames with fewer than 3 visible beads (never identifiable: the
  // identifier needs 3), and beads within their radius + 2 px of the image border (refused, as
  // their blob is cut).
  int64_t clear_missed_few = 0, clear_missed_border = 0;
  double sum_sq = 0;
  double Rms() const {
    return reported > wrong ? std::sqrt(sum_sq / (2.0 * (reported - wrong))) : 0.0;
  }
};

// Scores one observation against the renderer's truth: a bead reported more than 1 px from its
// index's true centre, or one the truth marks hidden, is a wrong index.
void Score(const BeadObservation& o, const std::vector<sim::BeadProjection>& truth,
           const std::vector<synthetic::Occluder>& occluders, const std::string& mode, int width,
           int height, Tally* t) {
  ++t->frames;
  std::vector<bool> got(truth.size(), false);
  for (const DetectedBead& b : o.beads) {
    ++t->reported;
    const bool ok = b.bead >= 0 && b.bead < static_cast<int>(truth.size()) &&
                    truth[b.bead].visible() && (b.uv - truth[b.bead].uv).norm() <= 1.0;
    if (!ok) {
      ++t->wrong;
      if (std::getenv("PLUMB_BENCH_VERBOSE")) {
        const bool known = b.bead >= 0 && b.bead < static_cast<int>(truth.size());
        std::fprintf(
            stderr, "wrong: camera %s frame %llu (%s) bead %d at (%.1f, %.1f): %s\n",
            o.camera_id.c_str(), static_cast<unsigned long long>(o.frame_sequence), mode.c_str(),
            b.bead, b.uv.x(), b.uv.y(),
            !known ? "no such bead"
            : !truth[b.bead].visible()
                ? (truth[b.bead].occluded ? "bead occluded" : "bead outside the image")
                : ("true centre " + std::to_string((b.uv - truth[b.bead].uv).norm()) + " px away")
                      .c_str());
      }
      continue;
    }
    got[b.bead] = true;
    t->sum_sq += (b.uv - truth[b.bead].uv).squaredNorm();
  }
  int num_visible = 0;
  for (const sim::BeadProjection& b : truth) num_visible += b.visible();
  for (size_t k = 0; k < truth.size(); ++k) {
    if (truth[k].visible()) {
      ++t->expected;
      t->missed += !got[k];
      bool clear = true;
      for (const synthetic::Occluder& oc : occluders) {
        const double margin = truth[k].radius_px + 2.0;
        clear &= truth[k].uv.x() + margin < oc.x_min || truth[k].uv.x() - margin > oc.x_max;
      }
      if (clear) {
        ++t->clear;
        t->clear_missed += !got[k];
        const double m = truth[k].radius_px + 2.0;
        if (!got[k] && num_visible < 3) {
          ++t->clear_missed_few;
        } else if (!got[k] &&
                   (truth[k].uv.x() < m || truth[k].uv.y() < m || truth[k].uv.x() > width - 1 - m ||
                    truth[k].uv.y() > height - 1 - m)) {
          ++t->clear_missed_border;
        }
      }
    }
  }
}

// Tracks `instants` instants of every camera of a room rendered with `render`.
Tally RunRoom(const synthetic::RenderOptions& render, int instants,
              tracker::LocalizationMethod method, int only_camera = -1) {
  const Room room = MakeRoom(render);
  Tally tally;
  const char* env_camera = std::getenv("PLUMB_BENCH_CAMERA");
  for (int c = 0; c < room.scene.NumCameras(); ++c) {
    if (only_camera >= 0 && c != only_camera) continue;
    if (only_camera < 0 && env_camera && c != std::atoi(env_camera)) {
      continue;
    }
    TrackerOptions o;
    o.localizer.method = method;
    auto t = BeadTracker::Create(room.scene.options.string, o);
    std::vector<std::vector<sim::BeadProjection>> truth(instants);
    std::vector<std::string> modes(instants);
    std::vector<BeadObservation> out;
    for (int i = 0; i < instants; ++i) {
      Rendered r = RenderFrame(room, c, i);
      truth[i] = std::move(r.truth);
      (void)(*t)->Process(r.frame, &out);
      modes[i] = tracker::FrameModeName((*t)->last_report().mode);
    }
    (*t)->Flush(&out);
    if (std::getenv("PLUMB_BENCH_VERBOSE")) {
      const tracker::TrackerSummary& sm = (*t)->summary();
      std::fprintf(
          stderr,
          "camera %d: frames %lld identified %lld tracked %lld ambiguous %lld "
          "no-string %lld fallback %lld fixed point learned %d\n",
          c, static_cast<long long>(sm.frames), static_cast<long long>(sm.frames_identified),
          static_cast<long long>(sm.frames_tracked), static_cast<long long>(sm.frames_ambiguous),
          static_cast<long long>(sm.frames_no_string), static_cast<long long>(sm.frames_fallback),
          sm.fixed_point_learned);
    }
    for (const BeadObservation& ob : out) {
      Score(ob, truth[ob.frame_sequence], room.renderers[c]->occluders(), modes[ob.frame_sequence],
            room.scene.cameras[c].info.width, room.scene.cameras[c].info.height, &tally);
    }
  }
  return tally;
}

void PrintAccuracyTable(bool quick) {
  std::printf("Accuracy against the renderer's truth (camera 0, %d frames, motion blur on):\n",
              quick ? 60 : 300);
  std::printf("  %-10s %-9s %8s %10s %8s %8s\n", "read_noise", "method", "beads", "rms_px", "wrong",
              "missed");
  for (const double noise : {1.0, 2.0, 4.0}) {
    for (const auto m :
         {tracker::LocalizationMethod::kCentroid, tracker::LocalizationMethod::kGaussianFit}) {
      synthetic::RenderOptions r = StandardRender(noise);
      const Tally t = RunRoom(r, quick ? 60 : 300, m, 0);
      std::printf("  %-10.1f %-9s %8lld %10.4f %8lld %8.4f\n", noise,
                  tracker::LocalizationMethodName(m), static_cast<long long>(t.reported), t.Rms(),
                  static_cast<long long>(t.wrong),
                  t.expected ? static_cast<double>(t.missed) / t.expected : 0.0);
    }
  }
}

// PLUMB_BENCH_ONLY_ID=1 prints only the identification table (PLUMB_BENCH_CAMERA=c: one camera).
void PrintTables(bool quick) {
  if (!std::getenv("PLUMB_BENCH_ONLY_ID")) PrintAccuracyTable(quick);
  const int instants = quick ? 100 : 1250;
  const auto start = std::chrono::steady_clock::now();
  const Tally id = RunRoom(StandardRender(2.0), instants, TrackerOptions{}.localizer.method);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf(
      "\nIdentification, default room (8 cameras x %d instants = %lld frames, 3 distractors and "
      "1 occluder per camera, read noise 2 DN):\n"
      "  beads reported %lld, wrong indices %lld, missed-bead rate %.4f (%lld of %lld visible), "
      "%.4f of the beads clear of occluder edges (%lld of %lld: %lld in frames with < 3 visible "
      "beads, %lld at the image border), rms %.4f px  [%.0f s incl. rendering]\n\n",
      instants, static_cast<long long>(id.frames), static_cast<long long>(id.reported),
      static_cast<long long>(id.wrong),
      id.expected ? static_cast<double>(id.missed) / id.expected : 0.0,
      static_cast<long long>(id.missed), static_cast<long long>(id.expected),
      id.clear ? static_cast<double>(id.clear_missed) / id.clear : 0.0,
      static_cast<long long>(id.clear_missed), static_cast<long long>(id.clear),
      static_cast<long long>(id.clear_missed_few), static_cast<long long>(id.clear_missed_border),
      id.Rms(), s);
  std::fflush(stdout);
}

}  // namespace
}  // namespace plumb

int main(int argc, char** argv) {
  bool quick = false;
  bool tables = true;
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      quick = true;
    } else if (std::strcmp(argv[i], "--no-tables") == 0) {
      tables = false;
    } else {
      args.push_back(argv[i]);
    }
  }
  int n = static_cast<int>(args.size());
  std::printf("row scanner: %s\n", plumb::tracker::RowScannerName());
  if (tables) plumb::PrintTables(quick);
  benchmark::Initialize(&n, args.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
