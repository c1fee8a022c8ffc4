// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: the timestamps.csv sidecar of a recorded camera (`plumb track`, the file
// backend), read through the backend's public path: Open(folder) and Configure() with
// timestamps=FILE, as a folder of four frames.
#include <cstdint>
#include <memory>
#include <string>

#include "capture/file/file_backend.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

struct Recording {
  std::string csv;
  std::unique_ptr<plumb::FrameSource> source;
};

Recording& TheRecording() {
  static Recording* r = [] {
    auto* rec = new Recording();
    const std::string folder = plumb::fuzz::ScratchDir() + "/cam0";
    std::filesystem::create_directory(folder);
    // Configure() matches rows to file names and counts; it does not decode the images.
    for (const char* name : {"frame0.png", "frame1.png", "frame2.png", "frame10.png"}) {
      plumb::fuzz::WriteFile(folder + "/" + name, nullptr, 0);
    }
    rec->csv = plumb::fuzz::ScratchDir() + "/timestamps.csv";
    static plumb::FileBackend backend;
    PLUMB_FUZZ_CHECK(backend.Initialize({}).ok());
    auto source = backend.Open("cam0=" + folder);
    PLUMB_FUZZ_CHECK(source.ok());
    rec->source = std::move(*source);
    return rec;
  }();
  return *r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  plumb::fuzz::QuietLogs();
  Recording& rec = TheRecording();
  plumb::fuzz::WriteFile(rec.csv, data, size);
  plumb::StreamConfig config;
  config.options["timestamps"] = rec.csv;
  (void)rec.source->Configure(config);
  return 0;
}
