// SPDX-License-Identifier: Apache-2.0
// Writes the seed corpora of the LCM fuzz targets: the proto samples (proto/proto_samples.h)
// encoded, small variants, and near-valid packets (truncated), one file each, into
// DIR/lcm_<type>/. Usage: write_lcm_seeds DIR.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "proto_samples.h"

namespace {

namespace s = plumb::proto_samples;
using plumb::bead_observation_t;
using plumb::calibration_t;
using plumb::command_t;
using plumb::status_t;
using plumb::status_v2_t;
using plumb::status_v4_t;

bool Write(const std::string& dir, const std::string& name, const std::vector<uint8_t>& bytes) {
  std::filesystem::create_directories(dir);
  std::ofstream out(dir + "/" + name, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}

// The sample, the variants, and the sample without its last byte (file names after `prefix`).
template <typename T>
bool WriteSet(const std::string& dir, const T& sample, const std::vector<T>& variants,
              const std::string& prefix = "") {
  std::vector<uint8_t> bytes = s::Encode(sample);
  bool ok = Write(dir, prefix + "sample.bin", bytes);
  for (size_t i = 0; i < variants.size(); ++i) {
    ok = Write(dir, prefix + "variant" + std::to_string(i) + ".bin", s::Encode(variants[i])) && ok;
  }
  bytes.pop_back();
  return Write(dir, prefix + "truncated.bin", bytes) && ok;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string root = argv[1];

  bead_observation_t no_beads = s::BeadObservation();
  no_beads.num_beads = 0;
  no_beads.bead_index.clear();
  no_beads.u.clear();
  no_beads.v.clear();
  no_beads.sigma_px.clear();
  no_beads.quality.clear();

  status_t no_cameras{};  // lcm-gen leaves numeric fields uninitialized: zero them.
  no_cameras.source = "plumbd";
  no_cameras.message = "idle";
  no_cameras.num_warnings = 1;
  no_cameras.warnings = {"cam3: no frames for 5 s"};

  status_v2_t no_cameras_v2{};
  no_cameras_v2.source = "capture-a";
  no_cameras_v2.message = "idle";

  status_v4_t no_cameras_v4 = s::StatusV4();  // The counters without cameras.
  no_cameras_v4.num_cameras = 0;
  for (auto* v :
       {&no_cameras_v4.frames, &no_cameras_v4.drops, &no_cameras_v4.observations,
        &no_cameras_v4.incomplete, &no_cameras_v4.reopens, &no_cameras_v4.lost_since_utime}) {
    v->clear();
  }
  no_cameras_v4.camera_ids.clear();
  no_cameras_v4.coverage.clear();
  no_cameras_v4.frame_rate_hz.clear();
  no_cameras_v4.camera_state.clear();

  command_t start = s::Command();
  start.command = command_t::START;
  start.target = "plumbd";
  start.argument = "2";
  command_t unknown = s::Command();
  unknown.command = 42;

  calibration_t failed{};
  failed.status = calibration_t::STATUS_FAILED;
  failed.world_frame = "";
  failed.num_warnings = 1;
  failed.warnings = {"degenerate motion: the string swung in one plane"};

  const bool ok = WriteSet(root + "/lcm_bead_observation", s::BeadObservation(), {no_beads}) &&
                  WriteSet(root + "/lcm_status", s::Status(), {no_cameras}) &&
                  WriteSet(root + "/lcm_status", s::StatusV2(), {no_cameras_v2}, "v2_") &&
                  WriteSet(root + "/lcm_status", s::StatusV4(), {no_cameras_v4}, "v4_") &&
                  WriteSet(root + "/lcm_command", s::Command(), {start, unknown}) &&
                  WriteSet(root + "/lcm_calibration", s::Calibration(), {failed});
  if (!ok) {
    std::fprintf(stderr, "cannot write the seeds under %s\n", root.c_str());
    return 1;
  }
  return 0;
}
