// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: OBS.csv (`plumb solve --observations`), parsed against a rig of three cameras
// and four beads; what it accepts is a valid dataset that writes and reads back to itself.
#include <cstdint>
#include <sstream>
#include <string>

#include "solver/io/observations_csv.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

const plumb::Rig& FuzzRig() {
  static const plumb::Rig kRig = [] {
    plumb::Rig r;
    r.cameras = {{"cam0", 640, 480}, {"1", 1280, 1024}, {"cam 2", 320, 240}};
    r.string.bead_distances_m = {0.0, 0.25, 0.5, 0.75};
    return r;
  }();
  return kRig;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  plumb::fuzz::QuietLogs();
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto read = plumb::ParseObservationsCsv(text, FuzzRig(), "fuzz.csv");
  if (!read.ok()) return 0;
  plumb::Dataset dataset;
  dataset.rig = FuzzRig();
  dataset.points = read->points;
  PLUMB_FUZZ_CHECK(dataset.Check().ok());
  std::ostringstream out;
  PLUMB_FUZZ_CHECK(plumb::WriteObservationsCsv(out, dataset).ok());
  auto again = plumb::ParseObservationsCsv(out.str(), FuzzRig(), "written.csv");
  PLUMB_FUZZ_CHECK(again.ok() && again->points.size() == read->points.size());
  for (size_t i = 0; i < read->points.size(); ++i) {
    const plumb::BeadPoint& a = read->points[i];
    const plumb::BeadPoint& b = again->points[i];
    PLUMB_FUZZ_CHECK(a.camera == b.camera && a.instant == b.instant && a.hanging == b.hanging &&
                     a.bead == b.bead && a.uv == b.uv && a.time_ns == b.time_ns);
  }
  return 0;
}
