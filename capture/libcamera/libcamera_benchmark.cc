// SPDX-License-Identifier: Apache-2.0
// Per-frame overhead of the libcamera backend through the seam: a fake camera that completes a
// request (on its own thread, as libcamera does) as soon as one is queued and paints nothing.
// The time per frame covers the completion hand-over between threads, the metadata, the
// zero-copy frame and the request requeued on release.
//
//   libcamera_benchmark
#include <benchmark/benchmark.h>
#include <libcamera/formats.h>

#include "capture/libcamera/fake_libcamera.h"
#include "capture/libcamera/libcamera_backend.h"

namespace plumb {
namespace {

void BM_LibcameraR8ZeroCopy(benchmark::State& state) {
  FakeLcCameraSpec spec;
  spec.formats = {libcamera::formats::R8};
  spec.sizes = {
      {static_cast<unsigned int>(state.range(0)), static_cast<unsigned int>(state.range(1))}};
  spec.paced = false;
  auto camera = std::make_shared<FakeLcCamera>(spec);
  camera->SetPainter([](unsigned int, uint8_t*, int, int, int, libcamera::PixelFormat) {});
  LibcameraBackend backend(
      std::make_shared<FakeLcManager>(std::vector<std::shared_ptr<FakeLcCamera>>{camera}));
  auto source = backend.Open(spec.id);
  StreamConfig config;
  config.pixel_format = "MONO8";
  config.width = static_cast<int>(state.range(0));
  config.height = static_cast<int>(state.range(1));
  config.buffer_count = 4;
  if (!source.ok() || !(*source)->Configure(config).ok() || !(*source)->Start().ok()) {
    state.SkipWithError("cannot start the fake camera");
    return;
  }
  for (auto _ : state) {
    StatusOr<Frame> f = (*source)->NextFrame(std::chrono::milliseconds(1000));
    if (!f.ok()) {
      state.SkipWithError(f.status().message().c_str());
      return;
    }
    benchmark::DoNotOptimize(f->image.data);
  }
  state.SetItemsProcessed(state.iterations());
  (void)(*source)->Stop();
}
BENCHMARK(BM_LibcameraR8ZeroCopy)
    ->Args({640, 480})
    ->Args({1280, 1024})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

}  // namespace
}  // namespace plumb

BENCHMARK_MAIN();
