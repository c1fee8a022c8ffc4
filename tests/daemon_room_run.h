// SPDX-License-Identifier: Apache-2.0
// plumbd on a synthetic room until its first calibration, for the end-to-end tests that check
// that calibration against the room's truth (daemon_wand_test, daemon_free_running_test).
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "solver/calibration.h"
#include "solver/io/calibration_json.h"
#include "tests/daemon_test_support.h"

namespace plumb::daemon_test {

// clang-tidy 14 reports an exception escaping the implicit special members of a plain struct
// (llvm/llvm-project#54668); RoomRun declares none of its own.
// NOLINTNEXTLINE(bugprone-exception-escape)
struct RoomRun {
  calibration_t message;    // The first calibration plumbd published (not failed).
  Calibration calibration;  // Its file, dir/state/calibration.json.
  nlohmann::json truth;     // `plumb simulate`'s ground_truth.json of the room.
};

// Writes `room_yaml` to dir/room.yaml and `config_yaml` to dir/plumbd.yaml, simulates the room's
// truth into dir/truth (no images), starts `plumbd` on the config with its state in dir/state and
// waits up to `timeout` for its first calibration. Fails the test (check HasFatalFailure()) when
// a step fails; `plumbd` is left running for the caller to stop.
inline void RunRoomUntilCalibrated(const std::string& dir, const std::string& room_yaml,
                                   const std::string& config_yaml, std::chrono::seconds timeout,
                                   Child* plumbd, RoomRun* run) {
  std::ofstream(dir + "/room.yaml") << room_yaml;
  std::ofstream(dir + "/plumbd.yaml") << config_yaml;
  std::string out;
  ASSERT_EQ(RunCommand({PlumbPath(), "simulate", "--room", dir + "/room.yaml", "--out",
                        dir + "/truth", "--frames", "1", "--no-images", "--quiet"},
                       &out),
            0)
      << out;
  Peer peer;
  ASSERT_TRUE(peer.good());
  ASSERT_TRUE(
      plumbd->Start({PlumbdPath(), "--config", dir + "/plumbd.yaml", "--state-dir", dir + "/state"},
                    dir + "/plumbd.log"));
  ASSERT_TRUE(
      peer.WaitFor([&] { return !peer.calibrations().empty() || !plumbd->Running(); }, timeout))
      << plumbd->Log();
  ASSERT_FALSE(peer.calibrations().empty()) << plumbd->Log();
  run->message = peer.calibrations().front();
  ASSERT_NE(run->message.status, +calibration_t::STATUS_FAILED) << plumbd->Log();
  // The calibration file is written after the message is sent.
  const std::string file = dir + "/state/calibration.json";
  ASSERT_TRUE(peer.WaitFor([&] { return std::filesystem::exists(file); }, std::chrono::seconds(10)))
      << plumbd->Log();
  StatusOr<Calibration> c = ReadCalibrationJson(file);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  run->calibration = *std::move(c);
  run->truth = nlohmann::json::parse(ReadFile(dir + "/truth/ground_truth.json"));
}

}  // namespace plumb::daemon_test
