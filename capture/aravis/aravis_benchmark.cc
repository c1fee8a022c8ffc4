// SPDX-License-Identifier: Apache-2.0
// Throughput of the Aravis backend over real GVSP on loopback: N emulated GigE cameras (Aravis'
// GigE Vision emulator, in this process, in a private network namespace) streaming MONO8 into a
// CaptureGroup. Reports delivered frames/s, CPU per frame (whole process, emulators included;
// and the receiving side alone: Aravis stream threads and plumb's grab threads), and the drop
// rate (frames lost or incomplete over frames sent).
//
//   aravis_benchmark --benchmark_filter=BM_AravisStream
//
// Arguments: cameras, width, height, frame rate (Hz), GVSP packet size (bytes).
#include <benchmark/benchmark.h>
#include <dirent.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "capture/aravis/aravis_backend.h"
#include "capture/aravis/fake_gige_camera.h"
#include "capture/capture_group.h"

namespace plumb {
namespace {

double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// CPU seconds of this process's threads whose name starts with one of `prefixes`.
double ThreadCpuSeconds(const std::vector<std::string>& prefixes) {
  double total = 0;
  const long ticks = sysconf(_SC_CLK_TCK);
  DIR* dir = opendir("/proc/self/task");
  if (dir == nullptr) return 0;
  while (dirent* e = readdir(dir)) {
    if (e->d_name[0] == '.') continue;
    const std::string base = std::string("/proc/self/task/") + e->d_name;
    std::string name;
    std::getline(std::ifstream(base + "/comm"), name);
    bool match = false;
    for (const std::string& p : prefixes) match = match || name.rfind(p, 0) == 0;
    if (!match) continue;
    std::string stat;
    std::getline(std::ifstream(base + "/stat"), stat);
    const size_t close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream fields(stat.substr(close + 2));
    std::string f;
    unsigned long long utime = 0, stime = 0;
    for (int i = 3; i <= 15 && fields >> f; ++i) {
      if (i == 14) utime = std::stoull(f);
      if (i == 15) stime = std::stoull(f);
    }
    total += static_cast<double>(utime + stime) / ticks;
  }
  closedir(dir);
  return total;
}

void BM_AravisStream(benchmark::State& state) {
  const int cameras = static_cast<int>(state.range(0));
  const int width = static_cast<int>(state.range(1));
  const int height = static_cast<int>(state.range(2));
  const double rate = static_cast<double>(state.range(3));
  const int packet = static_cast<int>(state.range(4));
  Status net = EnterPrivateLoopbackNetwork(8);
  if (!net.ok()) {
    state.SkipWithError(net.message().c_str());
    return;
  }
  std::vector<std::unique_ptr<FakeGigeCamera>> fakes;
  for (int c = 0; c < cameras; ++c) {
    FakeGigeCameraOptions o;
    o.address = "127.0.0." + std::to_string(2 + c);
    o.serial = "BENCH" + std::to_string(c);
    auto fake = FakeGigeCamera::Create(o);
    if (!fake.ok()) {
      state.SkipWithError(fake.status().message().c_str());
      return;
    }
    // A constant image: the benchmark measures transport, not painting.
    (*fake)->SetPainter(
        [](uint64_t, int64_t, uint8_t* data, int w, int h, int stride, PixelFormat) {
          for (int y = 0; y < h; y += 64) data[static_cast<size_t>(y) * stride] = 1;
        });
    fakes.push_back(std::move(*fake));
  }
  for (auto _ : state) {
    CaptureGroupOptions options;
    options.synchronize = false;
    std::atomic<uint64_t> frames{0};
    options.on_frame = [&](const Frame&) { ++frames; };
    CaptureGroup group(options);
    AravisBackend backend;
    for (int c = 0; c < cameras; ++c) {
      auto source = backend.Open(fakes[c]->address());
      if (!source.ok()) {
        state.SkipWithError(source.status().message().c_str());
        return;
      }
      StreamConfig config;
      config.pixel_format = "MONO8";
      config.width = width;
      config.height = height;
      config.frame_rate_hz = rate;
      config.buffer_count = 16;
      config.options["packet_size"] = std::to_string(packet);
      Status s = group.AddCamera(std::move(*source), config);
      if (!s.ok()) {
        state.SkipWithError(s.message().c_str());
        return;
      }
    }
    if (!group.Start().ok()) {
      state.SkipWithError("cannot start the group");
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // Warm-up.
    const uint64_t frames0 = frames.load();
    std::vector<CameraStatus> s0 = group.CameraStatuses();
    const double cpu0 = ProcessCpuSeconds();
    const double rx0 = ThreadCpuSeconds({"arv_gv_stream", "plumb-grab"});
    const auto t0 = std::chrono::steady_clock::now();
    std::this_thread::sleep_for(std::chrono::seconds(3));
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const uint64_t delivered = frames.load() - frames0;
    const double cpu = ProcessCpuSeconds() - cpu0;
    const double rx = ThreadCpuSeconds({"arv_gv_stream", "plumb-grab"}) - rx0;
    std::vector<CameraStatus> s1 = group.CameraStatuses();
    uint64_t lost = 0;
    for (int c = 0; c < cameras; ++c) {
      lost += (s1[c].source.frames_dropped - s0[c].source.frames_dropped) +
              (s1[c].source.frames_incomplete - s0[c].source.frames_incomplete);
    }
    (void)group.Stop();
    state.SetIterationTime(seconds);
    state.counters["frames_per_s"] = delivered / seconds;
    state.counters["MB_per_s"] = delivered * static_cast<double>(width) * height / seconds / 1e6;
    state.counters["cpu_ms_per_frame"] = delivered > 0 ? 1e3 * cpu / delivered : 0;
    state.counters["rx_cpu_ms_per_frame"] = delivered > 0 ? 1e3 * rx / delivered : 0;
    state.counters["drop_rate"] =
        delivered + lost > 0 ? static_cast<double>(lost) / (delivered + lost) : 0;
  }
}
BENCHMARK(BM_AravisStream)
    ->ArgNames({"cams", "w", "h", "hz", "packet"})
    ->Args({4, 1280, 1024, 30, 8000})
    ->Args({4, 1280, 1024, 30, 1500})
    ->Args({4, 1280, 1024, 60, 8000})
    ->Args({4, 1280, 1024, 100, 8000})
    ->Args({1, 1280, 1024, 100, 8000})
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace plumb

BENCHMARK_MAIN();
