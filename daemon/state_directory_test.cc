// SPDX-License-Identifier: Apache-2.0
// Tests of the state directory: atomic files, the session, archiving, calibration history, and
// the leftovers of a crash removed at the next start.
#include "daemon/state_directory.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

namespace plumb::plumbd {
namespace {
namespace fs = std::filesystem;

std::string Fresh(const std::string& name) {
  std::string d =
      ::testing::TempDir() + "/state_dir_test_" + std::to_string(::getpid()) + "_" + name;
  fs::remove_all(d);
  return d;
}
std::string Read(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(StateDirectoryTest, AtomicWriteReplacesAndLeavesNoTemporary) {
  const std::string d = Fresh("atomic");
  fs::create_directories(d);
  ASSERT_TRUE(WriteFileAtomically(d + "/a.json", "one").ok());
  ASSERT_TRUE(WriteFileAtomically(d + "/a.json", "two").ok());
  EXPECT_EQ(Read(d + "/a.json"), "two");
  int files = 0;
  for (const auto& e : fs::directory_iterator(d)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  EXPECT_EQ(WriteFileAtomically("/nonexistent/dir/a.json", "x").code(), StatusCode::kIoError);
}

TEST(StateDirectoryTest, SessionRoundTripAndCorruption) {
  const std::string d = Fresh("session");
  auto sd = StateDirectory::Open(d);
  ASSERT_TRUE(sd.ok()) << sd.status().ToString();
  auto s = sd->LoadSession();
  ASSERT_TRUE(s.ok());
  EXPECT_FALSE(s->collecting);
  EXPECT_EQ(s->last_calibration_id, -1);
  Session saved;
  saved.collecting = true;
  saved.hanging = 3;
  saved.last_calibration_id = 17;
  saved.collection_started_unix_ns = 123;
  saved.image_sizes["cam0"] = {1280, 1024};
  saved.image_sizes["cam 1"] = {640, 480};
  ASSERT_TRUE(sd->SaveSession(saved).ok());
  s = sd->LoadSession();
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(s->collecting);
  EXPECT_EQ(s->hanging, 3);
  EXPECT_EQ(s->last_calibration_id, 17);
  EXPECT_EQ(s->image_sizes, saved.image_sizes);
  std::ofstream(d + "/session.json")
      << R"({"collecting": false, "hanging": 0, "last_calibration_id": 2,)"
      << R"( "image_sizes": {"cam0": [0, 1024]}})";
  s = sd->LoadSession();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("image_sizes.cam0"), std::string::npos)
      << s.status().message();
  std::ofstream(d + "/session.json") << "{\"collecting\": tru";
  s = sd->LoadSession();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("session.json"), std::string::npos);
}

TEST(StateDirectoryTest, UnwritableDirectoryIsAnError) {
  if (::geteuid() == 0) {
    // Root writes anywhere; use a path below a regular file instead.
    const std::string f = Fresh("file");
    std::ofstream(f) << "x";
    EXPECT_FALSE(StateDirectory::Open(f + "/state").ok());
  } else {
    EXPECT_FALSE(StateDirectory::Open("/proc/plumb-state").ok());
  }
}

TEST(StateDirectoryTest, ArchiveAndHistory) {
  const std::string d = Fresh("history");
  auto sd = StateDirectory::Open(d);
  ASSERT_TRUE(sd.ok());
  std::ofstream(sd->ObservationLogPath()) << "events";
  ASSERT_TRUE(sd->ArchiveObservationLog().ok());
  EXPECT_FALSE(fs::exists(sd->ObservationLogPath()));
  int archived = 0;
  for (const auto& e : fs::directory_iterator(sd->HistoryPath())) {
    archived += e.path().filename().string().rfind("observations-", 0) == 0;
  }
  EXPECT_EQ(archived, 1);
  EXPECT_TRUE(sd->ArchiveObservationLog().ok());  // Nothing to archive: fine.

  for (int id = 0; id < 5; ++id) {
    auto folder = sd->PublishCalibration(
        id,
        [&](const std::string& dir) {
          std::ofstream(dir + "/calibration.json") << "{\"id\": " << id << "}";
          fs::create_directories(dir + "/opencv");
          std::ofstream(dir + "/opencv/cam0.yaml") << "%YAML:1.0\n";
          return Status::Ok();
        },
        3);
    ASSERT_TRUE(folder.ok()) << folder.status().ToString();
    EXPECT_EQ(Read(d + "/calibration.json"), "{\"id\": " + std::to_string(id) + "}");
    EXPECT_EQ(Read(d + "/current/calibration.json"), Read(d + "/calibration.json"));
    EXPECT_TRUE(fs::exists(d + "/current/opencv/cam0.yaml"));
  }
  int kept = 0;
  for (const auto& e : fs::directory_iterator(sd->HistoryPath())) kept += e.is_directory();
  EXPECT_EQ(kept, 3);

  // A writer that fails leaves the current calibration in place.
  auto failed = sd->PublishCalibration(
      9, [](const std::string&) { return IoError("disk full"); }, 3);
  EXPECT_FALSE(failed.ok());
  EXPECT_EQ(Read(d + "/current/calibration.json"), "{\"id\": 4}");
}

// Archives made within one clock tick (or after the clock stepped back) never replace each other.
TEST(StateDirectoryTest, ArchivesNeverReplaceEachOther) {
  const std::string d = Fresh("archives");
  auto sd = StateDirectory::Open(d);
  ASSERT_TRUE(sd.ok());
  for (int i = 0; i < 20; ++i) {
    std::ofstream(sd->ObservationLogPath()) << "events " << i;
    ASSERT_TRUE(sd->ArchiveObservationLog().ok());
  }
  std::set<std::string> contents;
  for (const auto& e : fs::directory_iterator(sd->HistoryPath())) contents.insert(Read(e.path()));
  EXPECT_EQ(contents.size(), 20u);
}

// What a SIGKILL can leave in the middle of publishing (a staged folder, a folder half removed,
// temporaries of atomic replaces) is removed at the next Open(); what is complete stays.
TEST(StateDirectoryTest, OpenRemovesTheLeftoversOfACrash) {
  const std::string d = Fresh("leftovers");
  ASSERT_TRUE(StateDirectory::Open(d).ok());
  const std::vector<std::string> leftovers = {d + "/history/.staging-7-20260101T000000Z000",
                                              d + "/history/.removing-1-20250101T000000Z000",
                                              d + "/.current-123"};
  for (const std::string& f : leftovers) {
    fs::create_directories(f);
    std::ofstream(f + "/calibration.json") << "{";
  }
  std::ofstream(d + "/session.json.tmp-99") << "{\"coll";
  std::ofstream(d + "/calibration.lcm.tmp") << "x";
  std::ofstream(d + "/session.json") << "{}";
  fs::create_directories(d + "/history/3-20260101T000000Z000");
  auto sd = StateDirectory::Open(d);
  ASSERT_TRUE(sd.ok());
  for (const std::string& f : leftovers) EXPECT_FALSE(fs::exists(f)) << f;
  EXPECT_FALSE(fs::exists(d + "/session.json.tmp-99"));
  EXPECT_FALSE(fs::exists(d + "/calibration.lcm.tmp"));
  EXPECT_TRUE(fs::exists(d + "/session.json"));
  EXPECT_TRUE(fs::exists(d + "/history/3-20260101T000000Z000"));
}

}  // namespace
}  // namespace plumb::plumbd
