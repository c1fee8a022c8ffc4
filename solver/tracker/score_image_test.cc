// SPDX-License-Identifier: Apache-2.0
// Tests of the score plane: each pixel format, polarity and colour mode, and bad input.
#include "solver/tracker/score_image.h"

#include <gtest/gtest.h>

#include "solver/tracker/tracker_test_util.h"

namespace plumb::tracker {
namespace {

using testing::Canvas;

int At(const Plane& p, int x, int y) { return p.At(x, y); }

TEST(ScoreImageTest, Mono8BrightIsUsedInPlaceAndDarkIsInverted) {
  Canvas c(16, 8, {10, 10, 10});
  c.AddDisk({8, 4}, 1.5, 200);
  const Frame f = c.Mono8(0, 1, 5);
  std::vector<uint8_t> buffer;
  StatusOr<Plane> bright = MakeScorePlane(f.image, ScoreOptions{}, &buffer);
  ASSERT_TRUE(bright.ok());
  EXPECT_EQ(bright->data, f.image.data);  // No copy.
  EXPECT_EQ(bright->stride_bytes, 21);
  ScoreOptions dark;
  dark.polarity = Polarity::kDark;
  StatusOr<Plane> inv = MakeScorePlane(f.image, dark, &buffer);
  ASSERT_TRUE(inv.ok());
  EXPECT_EQ(At(*inv, 0, 0), 255 - 10);
  EXPECT_EQ(At(*inv, 8, 4), 255 - At(*bright, 8, 4));
}

TEST(ScoreImageTest, Mono16KeepsSixteenBits) {
  Canvas c(8, 4, {1000.0 / 257, 1000.0 / 257, 1000.0 / 257});
  const Frame f = c.Mono16(0, 1);
  std::vector<uint8_t> buffer;
  StatusOr<Plane> p = MakeScorePlane(f.image, ScoreOptions{}, &buffer);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->bytes_per_sample, 2);
  EXPECT_EQ(p->max_value, 65535);
  EXPECT_EQ(At(*p, 3, 2), 1000);
  ScoreOptions dark;
  dark.polarity = Polarity::kDark;
  EXPECT_EQ(At(*MakeScorePlane(f.image, dark, &buffer), 3, 2), 65535 - 1000);
}

TEST(ScoreImageTest, ColourFormatsGiveTheSameLuminance) {
  Canvas c(10, 6, {40, 90, 160});
  c.AddDisk({5, 3}, 2, {100, 50, 20});
  std::vector<uint8_t> b1, b2, b3;
  const Frame rgb = c.Rgb8(0, 1);
  const Frame bgr = c.Rgb8(0, 1, true);
  const Frame yuyv = c.Yuyv(0, 1);
  const Plane p1 = *MakeScorePlane(rgb.image, ScoreOptions{}, &b1);
  const Plane p2 = *MakeScorePlane(bgr.image, ScoreOptions{}, &b2);
  const Plane p3 = *MakeScorePlane(yuyv.image, ScoreOptions{}, &b3);
  for (int y = 0; y < 6; ++y) {
    for (int x = 0; x < 10; ++x) {
      EXPECT_EQ(At(p1, x, y), At(p2, x, y));
      EXPECT_NEAR(At(p1, x, y), At(p3, x, y), 1);  // Y of YUYV is the same luma.
    }
  }
  // Background luma 0.299*40 + 0.587*90 + 0.114*160.
  EXPECT_NEAR(At(p1, 0, 0), 0.299 * 40 + 0.587 * 90 + 0.114 * 160, 1.0);
}

TEST(ScoreImageTest, BayerLuminanceFilterRemovesTheMosaic) {
  Canvas c(12, 10, {200, 100, 40});  // A coloured flat scene: the raw mosaic is a checkerboard.
  const Frame f = c.BayerRggb8(0, 1);
  std::vector<uint8_t> buffer;
  const Plane filtered = *MakeScorePlane(f.image, ScoreOptions{}, &buffer);
  for (int y = 0; y < 10; ++y) {
    for (int x = 0; x < 12; ++x) EXPECT_NEAR(At(filtered, x, y), (200 + 2 * 100 + 40) / 4.0, 1);
  }
  ScoreOptions raw;
  raw.bayer_mode = BayerMode::kRaw;
  std::vector<uint8_t> buffer2;
  const Plane r = *MakeScorePlane(f.image, raw, &buffer2);
  EXPECT_EQ(At(r, 0, 0), 200);  // R
  EXPECT_EQ(At(r, 1, 0), 100);  // G
  EXPECT_EQ(At(r, 1, 1), 40);   // B
}

TEST(ScoreImageTest, BayerDemosaicUsesTheRggbPattern) {
  // A pure red scene on an RGGB sensor must score as red in the RGB colour mode.
  Canvas c(16, 16, {230, 5, 5});
  const Frame f = c.BayerRggb8(0, 1);
  ScoreOptions red;
  red.color_mode = ColorMode::kRgb;
  red.color_rgb = {230, 5, 5};
  red.color_sigma = 20;
  ScoreOptions blue = red;
  blue.color_rgb = {5, 5, 230};
  std::vector<uint8_t> b1, b2;
  EXPECT_GT(At(*MakeScorePlane(f.image, red, &b1), 8, 8), 240);
  EXPECT_LT(At(*MakeScorePlane(f.image, blue, &b2), 8, 8), 5);
}

TEST(ScoreImageTest, RgbAndHsvColourModes) {
  Canvas c(30, 10, {20, 20, 20});
  c.AddDisk({5, 5}, 3, {200, 10, 10});     // Red bead.
  c.AddDisk({15, 5}, 3, {10, 200, 10});    // Green blob.
  c.AddDisk({25, 5}, 3, {210, 210, 210});  // White blob.
  const Frame f = c.Rgb8(0, 1);
  ScoreOptions rgb;
  rgb.color_mode = ColorMode::kRgb;
  rgb.color_rgb = {220, 30, 30};
  rgb.color_sigma = 40;
  ScoreOptions hsv;
  hsv.color_mode = ColorMode::kHsv;
  hsv.hue_deg = 0;
  for (const ScoreOptions& o : {rgb, hsv}) {
    std::vector<uint8_t> buffer;
    const Plane p = *MakeScorePlane(f.image, o, &buffer);
    EXPECT_GT(At(p, 5, 5), 150) << ColorModeName(o.color_mode);
    EXPECT_LT(At(p, 15, 5), 10) << ColorModeName(o.color_mode);
    EXPECT_LT(At(p, 25, 5), 10) << ColorModeName(o.color_mode);
    EXPECT_LT(At(p, 0, 0), 10) << ColorModeName(o.color_mode);
  }
  // Hue wraps around 360 degrees.
  hsv.hue_deg = 355;
  std::vector<uint8_t> buffer;
  EXPECT_GT(At(*MakeScorePlane(f.image, hsv, &buffer), 5, 5), 150);
}

TEST(ScoreImageTest, BadInputNamesTheProblem) {
  std::vector<uint8_t> buffer;
  ImageView empty;
  EXPECT_EQ(MakeScorePlane(empty, ScoreOptions{}, &buffer).status().code(),
            StatusCode::kInvalidArgument);
  const Frame f = Canvas(8, 8).Mono8(0, 1);
  ImageView zero = f.image;
  zero.height = 0;
  EXPECT_NE(MakeScorePlane(zero, ScoreOptions{}, &buffer).status().message().find("zero size"),
            std::string::npos);
  ImageView stride = f.image;
  stride.stride_bytes = 7;
  EXPECT_NE(MakeScorePlane(stride, ScoreOptions{}, &buffer).status().message().find("stride"),
            std::string::npos);
  ImageView unsupported = f.image;
  unsupported.format = static_cast<PixelFormat>(99);
  EXPECT_NE(
      MakeScorePlane(unsupported, ScoreOptions{}, &buffer).status().message().find("unsupported"),
      std::string::npos);
  ScoreOptions colour;
  colour.color_mode = ColorMode::kHsv;
  EXPECT_NE(MakeScorePlane(f.image, colour, &buffer).status().message().find("colour"),
            std::string::npos);
  ImageView mono16 = f.image;
  mono16.format = PixelFormat::kMono16;
  mono16.width = 4;
  mono16.data = f.image.data + 1;  // Misaligned 16-bit rows.
  EXPECT_FALSE(MakeScorePlane(mono16, ScoreOptions{}, &buffer).ok());
}

TEST(ScoreImageTest, ParseNamesAndCheckOptions) {
  EXPECT_EQ(*ParsePolarity("Dark"), Polarity::kDark);
  EXPECT_FALSE(ParsePolarity("grey").ok());
  EXPECT_EQ(*ParseColorMode("HSV"), ColorMode::kHsv);
  EXPECT_FALSE(ParseColorMode("lab").ok());
  EXPECT_EQ(*ParseBayerMode("raw"), BayerMode::kRaw);
  ScoreOptions o;
  EXPECT_TRUE(o.Check().ok());
  o.color_sigma = 0;
  EXPECT_FALSE(o.Check().ok());
  o = ScoreOptions{};
  o.hue_deg = 400;
  EXPECT_FALSE(o.Check().ok());
}

}  // namespace
}  // namespace plumb::tracker
