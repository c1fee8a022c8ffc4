// SPDX-License-Identifier: Apache-2.0
// Tests of the POINTS.csv reader: columns in any order, views and points indexed, and every
// malformed input refused with its file and line.
#include "solver/object3d/points_csv.h"

#include <gtest/gtest.h>

namespace plumb {
namespace {

const std::vector<CameraInfo> kCameras = {{"a", 640, 480}, {"b", 800, 600}};

TEST(PointsCsv, ReadsRowsInAnyColumnOrder) {
  const std::string text =
      "# surveyed target\n"
      "point,camera,view,x,y,z,u,v,extra\r\n"
      "p1,a,7,0.1,0.2,0.3,100.5,200.25,x\n"
      "p2,a,7,0.0,0.2,0.3,110,210,x\n"
      "\n"
      "p1,b,3,0.1,0.2,0.3,300,400,x\n";
  std::vector<std::string> warnings;
  auto in = ParsePointsCsv(text, kCameras, "P.csv", &warnings);
  ASSERT_TRUE(in.ok()) << in.status().ToString();
  EXPECT_EQ(in->views, (std::vector<int64_t>{3, 7}));
  ASSERT_EQ(in->points.size(), 2u);
  EXPECT_EQ(in->point_names[0], "p1");
  ASSERT_EQ(in->observations.size(), 3u);
  EXPECT_EQ(in->observations[0].camera, 0);
  EXPECT_EQ(in->observations[0].view, 1);
  EXPECT_EQ(in->observations[0].uv, Eigen::Vector2d(100.5, 200.25));
  EXPECT_EQ(in->observations[2].camera, 1);
  EXPECT_EQ(in->observations[2].view, 0);
  EXPECT_EQ(in->observations[2].source_row, 6);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("extra"), std::string::npos);
}

TEST(PointsCsv, BadInputNamesTheFileAndLine) {
  const std::string header = "camera,view,point,x,y,z,u,v\n";
  struct Case {
    std::string text;
    std::string message;
  };
  const Case cases[] = {
      {"camera,view,point,x,y,z,u\n", "P.csv:1: missing column 'v'"},
      {header + "a,1,p,0,0,0,1\n", "P.csv:2: 7 fields"},
      {header + "c,1,p,0,0,0,1,2\n", "P.csv:2: camera 'c' is not in the rig"},
      {header + "a,one,p,0,0,0,1,2\n", "P.csv:2: view 'one' is not an integer"},
      {header + "a,1,p,0,nan,0,1,2\n", "P.csv:2: y 'nan' is not a finite number"},
      {header + "a,1,p,0,0,0,1,2\nb,1,p,0,0,0.5,1,2\n",
       "P.csv:3: point 'p' has a different position"},
      {header + "a,1,p,0,0,0,1,2\na,1,p,0,0,0,3,4\nb,1,p,0,0,0,1,2\n", "sees point 'p' twice"},
      {header + "a,1,p,0,0,0,1,2\n", "camera 'b' of the rig has no row"},
      {header, "no point rows"},
  };
  for (const Case& c : cases) {
    auto in = ParsePointsCsv(c.text, kCameras, "P.csv");
    ASSERT_FALSE(in.ok()) << c.text;
    EXPECT_NE(in.status().message().find(c.message), std::string::npos)
        << in.status().message() << " | expected " << c.message;
  }
}

}  // namespace
}  // namespace plumb
