// SPDX-License-Identifier: Apache-2.0
// Tests of the OBS.csv reader and writer: tolerated variations, every rejected input, round trip.
#include "solver/io/observations_csv.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <random>
#include <sstream>

namespace plumb {
namespace {

Rig TestRig() {
  Rig rig;
  rig.cameras = {{"cam0", 640, 480}, {"7", 1280, 1024}};
  rig.string.bead_distances_m = {0.1, 0.2, 0.3};
  return rig;
}

StatusOr<ObservationsCsvReadResult> Parse(const std::string& text) {
  return ParseObservationsCsv(text, TestRig(), "obs.csv");
}

void ExpectError(const std::string& text, const std::string& fragment) {
  auto r = Parse(text);
  ASSERT_FALSE(r.ok()) << "accepted:\n" << text;
  EXPECT_NE(r.status().message().find(fragment), std::string::npos)
      << "message '" << r.status().message() << "' lacks '" << fragment << "'";
}

TEST(ObservationsCsv, ReadsPlainFile) {
  auto r = Parse("camera,instant,bead,u,v\ncam0,3,0,1.5,2.25\n7,-4,2,100,200\n");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->points.size(), 2u);
  EXPECT_EQ(r->points[0].camera.value(), 0);
  EXPECT_EQ(r->points[0].instant.value(), 3);
  EXPECT_EQ(r->points[0].bead, 0);
  EXPECT_DOUBLE_EQ(r->points[0].uv.x(), 1.5);
  EXPECT_DOUBLE_EQ(r->points[0].uv.y(), 2.25);
  EXPECT_EQ(r->points[0].time_ns, -1);
  EXPECT_EQ(r->points[0].hanging.value(), 0);
  EXPECT_EQ(r->points[1].camera.value(), 1);
  EXPECT_EQ(r->points[1].instant.value(), -4);
  EXPECT_TRUE(r->warnings.empty());
}

TEST(ObservationsCsv, ToleratesBomCrlfSpacesBlankLinesCommentsQuotesAndColumnOrder) {
  const std::string text =
      "\xEF\xBB\xBF# written by hand\r\n"
      "  v , U,hanging , bead,CAMERA, instant ,time_ns, extra\r\n"
      "\r\n"
      " 2.5 , 1.25 , 1 , 2 , \"cam0\" , 10 , 123456789 , x\r\n"
      "   \r\n"
      "4,3,1,1,7,10,,y\r\n"
      "4,3,,0,7,11,5,z";  // No final newline; empty hanging = 0.
  auto r = Parse(text);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->points.size(), 3u);
  EXPECT_EQ(r->points[0].camera.value(), 0);
  EXPECT_EQ(r->points[0].instant.value(), 10);
  EXPECT_EQ(r->points[0].bead, 2);
  EXPECT_DOUBLE_EQ(r->points[0].uv.x(), 1.25);
  EXPECT_DOUBLE_EQ(r->points[0].uv.y(), 2.5);
  EXPECT_EQ(r->points[0].time_ns, 123456789);
  EXPECT_EQ(r->points[0].hanging.value(), 1);
  EXPECT_EQ(r->points[1].time_ns, -1);
  EXPECT_EQ(r->points[2].hanging.value(), 0);
  ASSERT_EQ(r->warnings.size(), 1u);
  EXPECT_NE(r->warnings[0].find("extra"), std::string::npos);
}

TEST(ObservationsCsv, HeaderOnlyIsValidAndEmpty) {
  auto r = Parse("camera,instant,bead,u,v\n");
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->points.empty());
}

TEST(ObservationsCsv, RejectsBadInputNamingLine) {
  const std::string h = "camera,instant,bead,u,v\n";
  ExpectError("", "empty file");
  ExpectError("camera,instant,bead,u\ncam0,1,0,1\n", "lacks the column(s) 'v'");
  ExpectError("camera,bead,u,v\n", "'instant'");
  ExpectError("camera,instant,bead,u,v,u\n", "'u' appears twice");
  ExpectError(h + "cam0,1,0,1\n", "obs.csv:2: expected 5 fields");
  ExpectError(h + "cam0,1,0,1,2,3\n", "obs.csv:2: expected 5 fields");
  ExpectError(h + "cam0,1,0,1,2\ncam9,1,0,1,2\n", "obs.csv:3: camera 'cam9' is not in the rig");
  ExpectError(h + ",1,0,1,2\n", "camera field is empty");
  ExpectError(h + "cam0,one,0,1,2\n", "instant 'one' is not an integer");
  ExpectError(h + "cam0,1.5,0,1,2\n", "instant '1.5' is not an integer");
  ExpectError(h + "cam0,1,x,1,2\n", "bead 'x' is not an integer");
  ExpectError(h + "cam0,1,3,1,2\n", "obs.csv:2: bead index 3 is outside 0..2");
  ExpectError(h + "cam0,1,-1,1,2\n", "bead index -1");
  ExpectError(h + "cam0,1,0,abc,2\n", "u 'abc' is not a number");
  ExpectError(h + "cam0,1,0,1,\n", "v '' is not a number");
  ExpectError(h + "cam0,1,0,nan,2\n", "u = 'nan' is not finite");
  ExpectError(h + "cam0,1,0,1,-inf\n", "v = '-inf' is not finite");
  ExpectError(h + "cam0,1,0,1,1e999\n", "not finite");
  ExpectError(h + "cam0,1,0,1,2\ncam0,1,0,3,4\n",
              "obs.csv:3: duplicate observation of bead 0 by camera 'cam0' at instant 1 (first at "
              "line 2)");
  ExpectError(h + "\"cam0,1,0,1,2\n", "unterminated quoted field");
  ExpectError("camera,instant,bead,u,v,time_ns\ncam0,1,0,1,2,later\n",
              "time_ns 'later' is not an integer");
  // A negative time would be taken for "no time" and lost on writing (found by the obs_csv fuzzer).
  ExpectError("camera,instant,bead,u,v,time_ns\ncam0,1,0,1,2,-7000\n",
              "time_ns '-7000' is negative");
  ExpectError("camera,instant,bead,u,v,hanging\ncam0,1,0,1,2,0\ncam0,1,1,1,2,1\n",
              "instant 1 has hanging 1 but hanging 0 at line 2");
  ExpectError("camera,instant,bead,u,v,hanging\ncam0,1,0,1,2,-1\n", "hanging '-1'");
}

TEST(ObservationsCsv, SameBeadOfTwoCamerasIsNoDuplicate) {
  auto r = Parse("camera,instant,bead,u,v\ncam0,1,0,1,2\n7,1,0,1,2\ncam0,2,0,1,2\n");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->points.size(), 3u);
}

TEST(ObservationsCsv, MissingFileIsNotFound) {
  auto r = ReadObservationsCsv("/nonexistent/obs.csv", TestRig());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("/nonexistent/obs.csv"), std::string::npos);
}

TEST(ObservationsCsv, RoundTripIsExact) {
  Dataset dataset;
  dataset.rig = TestRig();
  dataset.rig.cameras.push_back({"odd, \"name\"", 10, 10});
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> uniform(-100.0, 1000.0);
  for (int instant = -3; instant < 20; ++instant) {
    for (int cam = 0; cam < 3; ++cam) {
      for (int bead = 0; bead < 3; ++bead) {
        BeadPoint p;
        p.camera = CameraIndex(cam);
        p.instant = InstantId(instant * 1000003LL);
        p.hanging = HangingId(instant > 10 ? 1 : 0);
        p.bead = bead;
        p.uv = {uniform(rng), uniform(rng)};
        p.time_ns = instant % 2 ? 1700000000000000000LL + instant : -1;
        dataset.points.push_back(p);
      }
    }
  }
  const std::string path =
      ::testing::TempDir() + "/observations_csv_roundtrip_" + std::to_string(::getpid()) + ".csv";
  ASSERT_TRUE(WriteObservationsCsv(path, dataset).ok());
  auto back = ReadDataset(path, dataset.rig);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->points.size(), dataset.points.size());
  for (size_t i = 0; i < dataset.points.size(); ++i) {
    const BeadPoint& a = dataset.points[i];
    const BeadPoint& b = back->points[i];
    EXPECT_EQ(a.camera, b.camera);
    EXPECT_EQ(a.instant, b.instant);
    EXPECT_EQ(a.hanging, b.hanging);
    EXPECT_EQ(a.bead, b.bead);
    EXPECT_EQ(a.uv.x(), b.uv.x());  // Bit-exact.
    EXPECT_EQ(a.uv.y(), b.uv.y());
    EXPECT_EQ(a.time_ns, b.time_ns);
  }
  std::remove(path.c_str());
}

TEST(ObservationsCsv, WriterOmitsOptionalColumnsWhenUnused) {
  Dataset dataset;
  dataset.rig = TestRig();
  BeadPoint p;
  p.uv = {1.0, 0.5};
  dataset.points.push_back(p);
  std::ostringstream out;
  ASSERT_TRUE(WriteObservationsCsv(out, dataset).ok());
  EXPECT_EQ(out.str(), "camera,instant,bead,u,v\ncam0,0,0,1,0.5\n");

  ObservationsCsvWriteOptions always;
  always.time_ns = ObservationsCsvWriteOptions::Column::kAlways;
  always.hanging = ObservationsCsvWriteOptions::Column::kAlways;
  std::ostringstream out2;
  ASSERT_TRUE(WriteObservationsCsv(out2, dataset, always).ok());
  EXPECT_EQ(out2.str(), "camera,instant,bead,u,v,time_ns,hanging\ncam0,0,0,1,0.5,,0\n");

  dataset.points[0].camera = CameraIndex(5);
  std::ostringstream out3;
  EXPECT_FALSE(WriteObservationsCsv(out3, dataset).ok());
}

}  // namespace
}  // namespace plumb
