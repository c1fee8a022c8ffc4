// SPDX-License-Identifier: Apache-2.0
// Writes the encoded bytes of every sample message (proto_samples.h) to DIR/<type>.bin, for the
// Python decoder test.
#include <cstdio>
#include <fstream>
#include <string>

#include "proto_samples.h"

namespace {
template <typename T>
bool Write(const std::string& dir, const std::string& name, const T& msg) {
  const std::vector<uint8_t> bytes = plumb::proto_samples::Encode(msg);
  std::ofstream out(dir + "/" + name + ".bin", std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUTPUT_DIR\n", argv[0]);
    return 2;
  }
  namespace s = plumb::proto_samples;
  const std::string dir = argv[1];
  const bool ok = Write(dir, "calibration_t", s::Calibration()) &&
                  Write(dir, "bead_observation_t", s::BeadObservation()) &&
                  Write(dir, "status_t", s::Status()) && Write(dir, "status_v2_t", s::StatusV2()) &&
                  Write(dir, "status_v4_t", s::StatusV4()) &&
                  Write(dir, "command_t", s::Command()) &&
                  Write(dir, "camera_intrinsics_t", s::Intrinsics(5)) &&
                  Write(dir, "camera_pose_t", s::Pose(5));
  if (!ok) {
    std::fprintf(stderr, "cannot write to %s\n", dir.c_str());
    return 1;
  }
  return 0;
}
