// SPDX-License-Identifier: Apache-2.0
// Per-frame overhead of the V4L2 backend through the system-call seam: the fake driver completes
// a frame whenever a buffer is queued and paints nothing, so the time per frame is the backend's
// own work (poll, DQBUF, sequence and timestamp bookkeeping, the zero-copy frame and its QBUF on
// release) plus the fake's bookkeeping; conversions (YUYV to grey, MJPEG decode) are measured
// on top.
//
//   v4l2_benchmark
#include <benchmark/benchmark.h>
#include <linux/videodev2.h>

#include <cstring>

#include "capture/v4l2/fake_v4l2_device.h"
#include "capture/v4l2/v4l2_backend.h"

namespace plumb {
namespace {

void Run(benchmark::State& state, uint32_t fourcc, const std::string& format, bool paint) {
  const int w = static_cast<int>(state.range(0));
  const int h = static_cast<int>(state.range(1));
  FakeV4l2DeviceSpec spec;
  spec.fourccs = {fourcc};
  spec.sizes = {{w, h}};
  auto fake = std::make_shared<FakeV4l2>(std::vector<FakeV4l2DeviceSpec>{spec});
  if (!paint) {
    fake->SetPainter(spec.path, [](uint32_t, uint8_t*, int, int, int, uint32_t) {});
  } else {
    fake->SetPainter(spec.path, [](uint32_t s, uint8_t* data, int w, int h, int stride, uint32_t) {
      for (int y = 0; y < h; ++y) std::memset(data + y * stride, (y + s) & 0xff, stride);
    });
  }
  V4l2Backend backend(fake);
  auto source = backend.Open(spec.path);
  StreamConfig config;
  config.pixel_format = format;
  config.width = w;
  config.height = h;
  config.buffer_count = 4;
  if (!source.ok() || !(*source)->Configure(config).ok() || !(*source)->Start().ok()) {
    state.SkipWithError("cannot start the fake device");
    return;
  }
  for (auto _ : state) {
    StatusOr<Frame> f = (*source)->NextFrame(std::chrono::milliseconds(1000));
    if (!f.ok()) {
      state.SkipWithError(f.status().message().c_str());
      return;
    }
    benchmark::DoNotOptimize(f->image.data);
  }  // Each frame is released at the end of its iteration: its buffer is queued again.
  state.SetItemsProcessed(state.iterations());
  state.counters["drops"] = static_cast<double>((*source)->stats().frames_dropped);
}

void BM_V4l2GreyZeroCopy(benchmark::State& state) { Run(state, V4L2_PIX_FMT_GREY, "MONO8", false); }
void BM_V4l2YuyvToGrey(benchmark::State& state) { Run(state, V4L2_PIX_FMT_YUYV, "MONO8", false); }
void BM_V4l2MjpegToGrey(benchmark::State& state) {
  Run(state, V4L2_PIX_FMT_MJPEG, "MONO8", true);  // Encoding in the fake dominates: see below.
}
BENCHMARK(BM_V4l2GreyZeroCopy)->Args({640, 480})->Args({1280, 1024})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_V4l2YuyvToGrey)->Args({640, 480})->Args({1280, 1024})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_V4l2MjpegToGrey)->Args({640, 480})->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace plumb

BENCHMARK_MAIN();
