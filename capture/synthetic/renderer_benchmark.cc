// SPDX-License-Identifier: Apache-2.0
// Speed of the synthetic renderer: one 1280x1024 frame, and one instant of the default room's
// 8 cameras (frames/s are reported as items/s), per pixel format and with/without blur/noise.
#include <benchmark/benchmark.h>

#include "capture/synthetic/renderer.h"
#include "capture/synthetic/room_config.h"

namespace plumb::synthetic {
namespace {

struct Room {
  SyntheticRoom room;
  sim::SimulatedScene scene;
  std::vector<std::unique_ptr<CameraRenderer>> renderers;
};

Room MakeRoom(PixelFormat format, bool blur, bool noise) {
  Room r;
  r.room = LoadRoom("default").value();
  r.room.render.pixel_format = format;
  r.room.render.motion_blur = blur;
  if (!noise) {
    r.room.render.read_noise_dn = 0.0;
    r.room.render.shot_noise_gain = 0.0;
  }
  r.scene = sim::BuildScene(r.room.scene).value();
  for (int c = 0; c < r.scene.NumCameras(); ++c) {
    r.renderers.push_back(CameraRenderer::Create(r.scene.cameras[c], r.room.scene.string,
                                                 r.room.scene.bead_radius_m, r.room.render, c)
                              .value());
  }
  return r;
}

// Args: pixel format, blur, noise.
// BM_ is Google Benchmark's convention, and the function name is the benchmark's name in its
// results (ARCHITECTURE.md quotes them).
// NOLINTNEXTLINE(readability-identifier-naming)
void BM_RenderInstant(benchmark::State& state) {
  const auto format = static_cast<PixelFormat>(state.range(0));
  Room r = MakeRoom(format, state.range(1) != 0, state.range(2) != 0);
  uint64_t k = 0;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark loop.
    const double t = 0.033 * static_cast<double>(k);
    for (const auto& renderer : r.renderers) {
      RenderedFrame f = renderer->Render(*r.scene.motion, t, 3000.0, k);
      benchmark::DoNotOptimize(f.frame.image.data);
    }
    ++k;
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(r.renderers.size()));
  state.SetLabel(std::string(PixelFormatName(format)) + (state.range(1) ? " blur" : "") +
                 (state.range(2) ? " noise" : ""));
  state.counters["instants_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderInstant)
    ->Args({static_cast<int>(PixelFormat::kMono8), 1, 1})
    ->Args({static_cast<int>(PixelFormat::kMono8), 0, 0})
    ->Args({static_cast<int>(PixelFormat::kMono8), 1, 0})
    ->Args({static_cast<int>(PixelFormat::kBayerRggb8), 1, 1})
    ->Args({static_cast<int>(PixelFormat::kRgb8), 1, 1})
    ->Args({static_cast<int>(PixelFormat::kYuyv), 1, 1})
    ->Unit(benchmark::kMillisecond);

// BM_ is Google Benchmark's convention, and the function name is the benchmark's name in its
// results (ARCHITECTURE.md quotes them).
// NOLINTNEXTLINE(readability-identifier-naming)
void BM_BuildBackground(benchmark::State& state) {
  SyntheticRoom room = LoadRoom("default").value();
  sim::SimulatedScene scene = sim::BuildScene(room.scene).value();
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark loop.
    auto r = CameraRenderer::Create(scene.cameras[0], room.scene.string, room.scene.bead_radius_m,
                                    room.render, 0);
    benchmark::DoNotOptimize(r.ok());
  }
}
BENCHMARK(BM_BuildBackground)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace plumb::synthetic

BENCHMARK_MAIN();
