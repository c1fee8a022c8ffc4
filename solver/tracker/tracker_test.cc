// SPDX-License-Identifier: Apache-2.0
// Tests of the BeadTracker on drawn frame sequences with known truth: identities (occlusion,
// distractors, nearly vertical string, string leaving the image, re-hung string, static string),
// every pixel format, colour and polarity, and bad input.
#include "solver/tracker/tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "solver/math/constants.h"
#include "solver/tracker/tracker_test_util.h"

namespace plumb::tracker {
namespace {

using testing::Canvas;
using testing::SwingScene;

struct Score {
  int frames = 0;
  int expected = 0;  // Beads expected visible.
  int reported = 0;
  int wrong = 0;  // Reported with an index whose true position is > 1 px away (or hidden).
  int missed = 0;
  double sum_sq = 0;
  int tracked = 0;
  double Rms() const {
    return reported > wrong ? std::sqrt(sum_sq / (2.0 * (reported - wrong))) : 0;
  }
  double MissRate() const { return expected ? static_cast<double>(missed) / expected : 0; }
};

using FrameMaker = std::function<Frame(const Canvas&, int frame)>;

Frame MakeMono8(const Canvas& c, int frame) { return c.Mono8(2.0, 1000 + frame); }

// Runs the tracker over `frames` frames of `scene` and scores it against the truth.
Score RunScene(const SwingScene& scene, int frames, const TrackerOptions& options,
               const FrameMaker& make = MakeMono8, BeadTracker** keep = nullptr) {
  BeadString string;
  string.bead_distances_m = scene.distances_m;
  auto tracker = BeadTracker::Create(string, options);
  EXPECT_TRUE(tracker.ok()) << tracker.status().ToString();
  std::vector<BeadObservation> obs;
  Score score;
  for (int f = 0; f < frames; ++f) {
    Frame frame = make(scene.Draw(f), f);
    frame.sequence = f;
    frame.camera_id = "cam";
    EXPECT_TRUE((*tracker)->Process(frame, &obs).ok());
  }
  (*tracker)->Flush(&obs);
  EXPECT_EQ(static_cast<int>(obs.size()), frames);
  for (const BeadObservation& o : obs) {
    const int f = static_cast<int>(o.frame_sequence);
    const auto truth = scene.Truth(f);
    ++score.frames;
    std::vector<bool> got(truth.size(), false);
    for (const DetectedBead& b : o.beads) {
      ++score.reported;
      const bool known = b.bead >= 0 && b.bead < static_cast<int>(truth.size());
      const double err = known ? (b.uv - truth[b.bead].first).norm() : 1e9;
      if (!known || err > 1.0 || scene.bead_occluded(f, b.bead)) {
        ++score.wrong;
        continue;
      }
      got[b.bead] = true;
      score.sum_sq += err * err;
    }
    for (size_t k = 0; k < truth.size(); ++k) {
      if (truth[k].second) {
        ++score.expected;
        if (!got[k]) ++score.missed;
      }
    }
  }
  score.tracked = static_cast<int>((*tracker)->summary().frames_tracked);
  if (keep) *keep = tracker->release();
  return score;
}

void Print(const char* name, const Score& s) {
  std::printf("%-28s frames %4d  beads %5d  wrong %d  missed %.4f  rms %.4f px  tracked %d\n", name,
              s.frames, s.reported, s.wrong, s.MissRate(), s.Rms(), s.tracked);
}

TEST(BeadTrackerTest, SwingingStringLearnsTheFixedPointAndTracks) {
  SwingScene scene;
  BeadTracker* raw = nullptr;
  const Score s = RunScene(scene, 150, TrackerOptions{}, MakeMono8, &raw);
  std::unique_ptr<BeadTracker> tracker(raw);
  Print("swinging", s);
  EXPECT_EQ(s.wrong, 0);
  EXPECT_LT(s.MissRate(), 0.01);
  EXPECT_LT(s.Rms(), 0.05);
  EXPECT_GT(s.tracked, 100);  // Most frames in ROI mode.
  ASSERT_TRUE(tracker->fixed_point_image().has_value());
  EXPECT_LT((*tracker->fixed_point_image() - scene.fixed_point).norm(), 1.0);
  EXPECT_EQ(tracker->summary().fixed_point_learned, 1);
}

// A free wand's tracker run over frames 0..frames-1, frame f drawn from scene_at(f) with the
// noise seed seed + f, scored against the truth: `complete` frames show every bead in the image;
// of those, `any` got an identification, `all` every bead identified; `wrong` beads are reported
// farther than 1 px from the true position of the index they were given.
struct WandScore {
  int observations = 0;
  int complete = 0, any = 0, all = 0, wrong = 0;
  bool fixed_point_learned = false;
};

WandScore RunWand(const std::vector<double>& distances_m,
                  const std::function<SwingScene(int)>& scene_at, int frames, uint64_t seed) {
  BeadString wand;
  wand.bead_distances_m = distances_m;
  wand.motion = StringMotion::kFree;
  auto tracker = BeadTracker::Create(wand, TrackerOptions{});
  EXPECT_TRUE(tracker.ok()) << tracker.status().ToString();
  WandScore score;
  if (!tracker.ok()) return score;
  std::vector<BeadObservation> obs;
  for (int f = 0; f < frames; ++f) {
    Frame frame = scene_at(f).Draw(f).Mono8(2.0, seed + f);
    frame.sequence = f;
    frame.camera_id = "cam";
    EXPECT_TRUE((*tracker)->Process(frame, &obs).ok()) << f;
  }
  (*tracker)->Flush(&obs);
  score.observations = static_cast<int>(obs.size());
  score.fixed_point_learned = (*tracker)->fixed_point_image().has_value();
  for (const BeadObservation& o : obs) {
    const int f = static_cast<int>(o.frame_sequence);
    const auto truth = scene_at(f).Truth(f);
    bool all = true;
    for (const auto& t : truth) all &= t.second;
    score.complete += all;
    score.any += !o.beads.empty() && all;
    score.all += o.beads.size() == truth.size() && all;
    for (const DetectedBead& b : o.beads) {
      if ((b.uv - truth[b.bead].first).norm() > 1.0) ++score.wrong;
    }
  }
  return score;
}

// A free wand (string.motion: free) of three beads with unequal gaps waved through the image in
// every direction, upside down included: no fixed point to learn, every frame identified on its
// own, never with a wrong index; frames where a bead is out of the image are skipped.
TEST(BeadTrackerTest, FreeWandIsIdentifiedFromItsSpacingAlone) {
  SwingScene base;
  base.distances_m = {0.0, 0.2, 0.5};
  base.pixels_per_m = 360.0;
  base.amplitude_rad = 3.0;  // The angle sweeps more than a half turn.
  auto scene_at = [&](int f) {
    SwingScene sc = base;
    sc.fixed_point = {320.0 + 140.0 * std::sin(0.21 * f), 240.0 + 90.0 * std::cos(0.17 * f)};
    return sc;
  };
  constexpr int kFrames = 120;
  const WandScore s = RunWand(base.distances_m, scene_at, kFrames, 500);
  ASSERT_EQ(s.observations, kFrames);
  EXPECT_EQ(s.wrong, 0);
  ASSERT_GT(s.complete, 60);
  EXPECT_GE(s.any, 0.9 * s.complete) << s.any << " of " << s.complete;
  EXPECT_FALSE(s.fixed_point_learned);
}

// A 2-bead wand: both orders fit any spacing. It starts with bead 0 as the upper end (the
// default direction prior), then each frame keeps the end nearer the previous frame's bead 0,
// through more than a half turn (bead 0 below bead 1 for a while): never a wrong index.
TEST(BeadTrackerTest, TwoBeadWandIsFollowedFromFrameToFrame) {
  SwingScene base;
  base.distances_m = {0.0, 0.5};
  base.pixels_per_m = 300.0;
  base.amplitude_rad = 2.6;  // From hanging down to above the horizontal and back.
  base.period_frames = 90.0;
  auto scene_at = [&](int f) {
    SwingScene sc = base;
    sc.fixed_point = {320.0 + 60.0 * std::sin(0.05 * f), 240.0 + 40.0 * std::cos(0.04 * f)};
    return sc;
  };
  constexpr int kFrames = 150;
  int upside_down = 0;
  for (int f = 0; f < kFrames; ++f) {
    const auto truth = scene_at(f).Truth(f);
    upside_down += truth[0].first.y() > truth[1].first.y();
  }
  const WandScore s = RunWand(base.distances_m, scene_at, kFrames, 700);
  ASSERT_EQ(s.observations, kFrames);
  EXPECT_GT(upside_down, 20);  // The test means something: bead 0 is the lower end at times.
  EXPECT_EQ(s.wrong, 0);
  ASSERT_GT(s.complete, 100);
  EXPECT_GE(s.all, 0.95 * s.complete) << s.all << " of " << s.complete;
}

// Without a direction prior a 2-bead wand cannot be started: every frame is refused saying why;
// a fixed string still needs 3 beads.
TEST(BeadTrackerTest, TwoBeadWandWithoutAPriorIsRefusedWithAReason) {
  SwingScene sc;
  sc.distances_m = {0.0, 0.5};
  sc.pixels_per_m = 300.0;
  BeadString wand;
  wand.bead_distances_m = sc.distances_m;
  wand.motion = StringMotion::kFree;
  TrackerOptions options;
  options.fallback_direction = FallbackDirection::kNone;
  auto tracker = BeadTracker::Create(wand, options);
  ASSERT_TRUE(tracker.ok()) << tracker.status().ToString();
  std::vector<BeadObservation> obs;
  for (int f = 0; f < 5; ++f) {
    Frame frame = sc.Draw(f).Mono8(2.0, 900 + f);
    frame.sequence = f;
    frame.camera_id = "cam";
    ASSERT_TRUE((*tracker)->Process(frame, &obs).ok());
    EXPECT_FALSE((*tracker)->last_report().success);
    EXPECT_NE((*tracker)->last_report().message.find("tracker.fallback_direction"),
              std::string::npos)
        << (*tracker)->last_report().message;
  }
  (*tracker)->Flush(&obs);
  for (const BeadObservation& o : obs) EXPECT_TRUE(o.beads.empty());
  BeadString fixed = wand;
  fixed.motion = StringMotion::kFixedPoint;
  fixed.bead_distances_m = {0.25, 0.5};
  auto refused = BeadTracker::Create(fixed, TrackerOptions{});
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("at least 3 beads"), std::string::npos);
}

TEST(BeadTrackerTest, OccludedBeadKeepsTheOthersIndices) {
  SwingScene scene;
  scene.occluded_bead = 2;
  scene.occlude_from = 40;
  scene.occlude_to = 70;
  const Score s = RunScene(scene, 110, TrackerOptions{});
  Print("occluded bead 2", s);
  EXPECT_EQ(s.wrong, 0);
  EXPECT_LT(s.MissRate(), 0.01);
  // The first bead hidden during the bootstrap, too.
  scene.occluded_bead = 0;
  scene.occlude_from = 0;
  scene.occlude_to = 30;
  const Score s0 = RunScene(scene, 90, TrackerOptions{});
  Print("occluded bead 0 (bootstrap)", s0);
  EXPECT_EQ(s0.wrong, 0);
  EXPECT_LT(s0.MissRate(), 0.02);
}

TEST(BeadTrackerTest, DistractorsAreRejected) {
  SwingScene scene;
  scene.distractors = true;
  scene.texture = 10;
  const Score s = RunScene(scene, 120, TrackerOptions{});
  Print("distractors", s);
  EXPECT_EQ(s.wrong, 0);
  EXPECT_LT(s.MissRate(), 0.01);
}

TEST(BeadTrackerTest, NearlyVerticalString) {
  SwingScene scene;
  scene.amplitude_rad = 0.004;  // The beads stay within ~2 px of one column.
  const Score s = RunScene(scene, 80, TrackerOptions{});
  Print("nearly vertical", s);
  EXPECT_EQ(s.wrong, 0);
  // Such a still string cannot teach the fixed point: the fallback direction (bead 0 up)
  // identifies it, and no index is wrong.
  EXPECT_LT(s.MissRate(), 0.01);
}

TEST(BeadTrackerTest, StringLeavingTheImage) {
  SwingScene scene;
  scene.fixed_point = {320, -60};  // The fixed point's image is above the frame.
  scene.pixels_per_m = 430;
  scene.amplitude_rad = 0.9;  // The lower beads leave through the sides.
  scene.period_frames = 60;
  const Score s = RunScene(scene, 180, TrackerOptions{});
  Print("leaving the image", s);
  EXPECT_EQ(s.wrong, 0);
  EXPECT_LT(s.MissRate(), 0.05);
}

// A camera that sees only the three far beads of a uniform string, its fixed point far above
// the frame: every frame ties in many ways (each shift, both directions), yet the one static
// fixed point among the ties is learned, and the frames are identified without a wrong index.
TEST(BeadTrackerTest, CameraSeeingOnlyThreeBeadsOfAUniformString) {
  SwingScene scene;
  scene.distances_m = {0.2, 0.4, 0.6, 0.8, 1.0, 1.2};
  scene.fixed_point = {320, -230};
  scene.pixels_per_m = 380;
  scene.amplitude_rad = 0.35;
  const Score s = RunScene(scene, 120, TrackerOptions{});
  Print("three beads, fixed point out", s);
  EXPECT_EQ(s.wrong, 0);
  EXPECT_GT(s.expected, 120 * 3 - 10);  // Three beads in (almost) every frame.
  EXPECT_LT(s.MissRate(), 0.05);
  // Learned during the recording (then tracked), not only at its end: what a live camera needs.
  EXPECT_GT(s.tracked, 80);
}

TEST(BeadTrackerTest, ReHungStringIsLearnedAgain) {
  SwingScene a;
  SwingScene b = a;
  b.fixed_point = {250, 60};
  b.amplitude_rad = 0.4;
  BeadString string;
  string.bead_distances_m = a.distances_m;
  auto tracker = BeadTracker::Create(string);
  ASSERT_TRUE(tracker.ok());
  std::vector<BeadObservation> obs;
  for (int f = 0; f < 200; ++f) {
    const SwingScene& scene = f < 90 ? a : b;
    Frame frame = scene.Draw(f).Mono8(2.0, f);
    frame.sequence = f;
    ASSERT_TRUE((*tracker)->Process(frame, &obs).ok());
  }
  (*tracker)->Flush(&obs);
  ASSERT_EQ(obs.size(), 200u);
  EXPECT_EQ((*tracker)->summary().fixed_point_learned, 2);
  ASSERT_TRUE((*tracker)->fixed_point_image().has_value());
  EXPECT_LT((*(*tracker)->fixed_point_image() - b.fixed_point).norm(), 1.0);
  int wrong = 0, reported_after = 0;
  for (const BeadObservation& o : obs) {
    const int f = static_cast<int>(o.frame_sequence);
    const auto truth = (f < 90 ? a : b).Truth(f);
    for (const DetectedBead& d : o.beads) {
      wrong += (d.uv - truth[d.bead].first).norm() > 1.0;
      reported_after += f >= 150;
    }
  }
  EXPECT_EQ(wrong, 0);
  EXPECT_GT(reported_after, 45 * 5);  // Identified again well before the end.
  // No frame lost to the change: the frames from the first one of the new hanging were held
  // and identified with the new fixed point; they start hanging 1.
  int identified_after_change = 0;
  for (const BeadObservation& o : obs) {
    identified_after_change += o.frame_sequence >= 90 && !o.beads.empty();
  }
  EXPECT_GE(identified_after_change, 108);
  ASSERT_EQ((*tracker)->summary().hanging_starts.size(), 1u);
  EXPECT_GE((*tracker)->summary().hanging_starts[0], 90u);
  EXPECT_LE((*tracker)->summary().hanging_starts[0], 92u);
  EXPECT_EQ((*tracker)->summary().HangingOf(89), 0);
  EXPECT_EQ((*tracker)->summary().HangingOf(150), 1);
}

TEST(BeadTrackerTest, StaticStringUsesTheFallbackDirectionOrNothing) {
  SwingScene scene;
  scene.amplitude_rad = 0;  // Hangs still, straight down.
  scene.period_frames = 1e9;
  TrackerOptions o;
  o.bootstrap_max_frames = 20;
  const Score s = RunScene(scene, 40, o);
  EXPECT_EQ(s.wrong, 0);
  EXPECT_LT(s.MissRate(), 0.01);
  o.fallback_direction = FallbackDirection::kNone;
  const Score none = RunScene(scene, 40, o);
  EXPECT_EQ(none.wrong, 0);
  EXPECT_EQ(none.reported, 0);  // A symmetric, still string cannot be oriented.
  // Upside-down camera: bead 0 at the bottom of the image. With "down" it is right; with the
  // default "up" prior it would be reversed, so this also proves the prior is what decides.
  scene.fixed_point = {320, 450};
  scene.amplitude_rad = kPi;
  o.fallback_direction = FallbackDirection::kIndexZeroDown;
  const Score down = RunScene(scene, 40, o);
  EXPECT_EQ(down.wrong, 0);
  EXPECT_LT(down.MissRate(), 0.01);
}

// One test per pixel format: the same swinging scene through every format the backends deliver,
// with unequal colour channels so that the conversions matter.
void ExpectFormatWorks(const char* name, const FrameMaker& make, const TrackerOptions& options,
                       double max_rms) {
  SwingScene scene;
  scene.background_color = {0.8, 1.0, 1.3};
  scene.bead_color = {1.0, 0.9, 0.8};
  const Score s = RunScene(scene, 45, options, make);
  Print(name, s);
  EXPECT_EQ(s.wrong, 0) << name;
  EXPECT_LT(s.MissRate(), 0.01) << name;
  EXPECT_LT(s.Rms(), max_rms) << name;
}

TEST(BeadTrackerFormatTest, Mono8) { ExpectFormatWorks("MONO8", MakeMono8, {}, 0.05); }
TEST(BeadTrackerFormatTest, Mono8PaddedStride) {
  ExpectFormatWorks(
      "MONO8 padded stride", [](const Canvas& c, int f) { return c.Mono8(2.0, f, 13); }, {}, 0.05);
}
TEST(BeadTrackerFormatTest, Mono16) {
  ExpectFormatWorks(
      "MONO16", [](const Canvas& c, int f) { return c.Mono16(2.0, f); }, {}, 0.05);
}
TEST(BeadTrackerFormatTest, Mono16TwelveBitData) {
  // A 12-bit camera in a 16-bit container: the automatic threshold follows the data's depth.
  ExpectFormatWorks(
      "MONO16 12-bit",
      [](const Canvas& c, int f) {
        Frame frame = c.Mono16(2.0, f);
        uint16_t* px = const_cast<uint16_t*>(reinterpret_cast<const uint16_t*>(frame.image.data));
        for (int i = 0; i < frame.image.width * frame.image.height; ++i) px[i] >>= 4;
        return frame;
      },
      {}, 0.05);
}
TEST(BeadTrackerFormatTest, Yuyv) {
  ExpectFormatWorks(
      "YUYV", [](const Canvas& c, int f) { return c.Yuyv(2.0, f); }, {}, 0.05);
}
TEST(BeadTrackerFormatTest, Rgb8) {
  ExpectFormatWorks(
      "RGB8", [](const Canvas& c, int f) { return c.Rgb8(2.0, f); }, {}, 0.05);
}
TEST(BeadTrackerFormatTest, Bgr8) {
  ExpectFormatWorks(
      "BGR8", [](const Canvas& c, int f) { return c.Rgb8(2.0, f, true); }, {}, 0.05);
}
TEST(BeadTrackerFormatTest, BayerRggb8LuminanceFilter) {
  ExpectFormatWorks(
      "BAYER_RGGB8 filter", [](const Canvas& c, int f) { return c.BayerRggb8(2.0, f); }, {}, 0.05);
}
TEST(BeadTrackerFormatTest, BayerRggb8Raw) {
  TrackerOptions raw;
  raw.score.bayer_mode = BayerMode::kRaw;
  ExpectFormatWorks(
      "BAYER_RGGB8 raw", [](const Canvas& c, int f) { return c.BayerRggb8(2.0, f); }, raw, 0.08);
}

TEST(BeadTrackerTest, ColouredBeadsAmongWhiteDistractors) {
  SwingScene scene;
  scene.bead_color = {1.0, 0.15, 0.1};  // Red beads.
  scene.distractors = true;             // White lamp and markers.
  TrackerOptions rgb;
  rgb.score.color_mode = ColorMode::kRgb;
  rgb.score.color_rgb = {205, 60, 52};  // The bead's colour over the background.
  rgb.score.color_sigma = 50;
  TrackerOptions hsv;
  hsv.score.color_mode = ColorMode::kHsv;
  hsv.score.hue_deg = 2;
  for (const TrackerOptions* o : {&rgb, &hsv}) {
    const Score s = RunScene(scene, 45, *o, [](const Canvas& c, int f) { return c.Rgb8(2.0, f); });
    Print(ColorModeName(o->score.color_mode), s);
    EXPECT_EQ(s.wrong, 0);
    EXPECT_LT(s.MissRate(), 0.01);
    EXPECT_LT(s.Rms(), 0.08);
  }
}

TEST(BeadTrackerTest, DarkBeadsOnABrightBackground) {
  SwingScene scene;
  scene.background = 220;
  scene.bead_amplitude = -170;
  TrackerOptions o;
  o.score.polarity = Polarity::kDark;
  const Score s = RunScene(scene, 60, o);
  Print("dark beads", s);
  EXPECT_EQ(s.wrong, 0);
  EXPECT_LT(s.MissRate(), 0.01);
  EXPECT_LT(s.Rms(), 0.05);
}

TEST(BeadTrackerTest, BadInputIsRefusedAndLeavesTheTrackerUsable) {
  BeadString string;
  string.bead_distances_m = SwingScene{}.distances_m;
  auto tracker = BeadTracker::Create(string);
  ASSERT_TRUE(tracker.ok());
  std::vector<BeadObservation> obs;
  Frame empty;
  EXPECT_EQ((*tracker)->Process(empty, &obs).code(), StatusCode::kInvalidArgument);
  Frame good = SwingScene{}.Draw(0).Mono8(2.0, 1);
  Frame zero = good;
  zero.image.width = 0;
  EXPECT_EQ((*tracker)->Process(zero, &obs).code(), StatusCode::kInvalidArgument);
  Frame stride = good;
  stride.image.stride_bytes = good.image.width - 1;
  const Status s = (*tracker)->Process(stride, &obs);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("stride"), std::string::npos) << s.message();
  Frame format = good;
  format.image.format = static_cast<PixelFormat>(77);
  EXPECT_EQ((*tracker)->Process(format, &obs).code(), StatusCode::kInvalidArgument);
  Frame odd = Canvas(33, 10).Yuyv(0, 1);
  odd.image.width = 33;
  EXPECT_EQ((*tracker)->Process(odd, &obs).code(), StatusCode::kInvalidArgument);
  TrackerOptions colour;
  colour.score.color_mode = ColorMode::kRgb;
  auto colour_tracker = BeadTracker::Create(string, colour);
  ASSERT_TRUE(colour_tracker.ok());
  EXPECT_EQ((*colour_tracker)->Process(good, &obs).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(obs.empty());
  EXPECT_EQ((*tracker)->summary().frames, 0);
  // Still usable.
  EXPECT_TRUE((*tracker)->Process(good, &obs).ok());
  (*tracker)->Flush(&obs);
  EXPECT_EQ(obs.size(), 1u);
}

TEST(BeadTrackerTest, FramesWithoutTheStringYieldEmptyObservations) {
  BeadString string;
  string.bead_distances_m = SwingScene{}.distances_m;
  auto tracker = BeadTracker::Create(string);
  ASSERT_TRUE(tracker.ok());
  std::vector<BeadObservation> obs;
  for (int f = 0; f < 10; ++f) {
    Canvas c(320, 240);
    if (f % 3 == 0) c.AddDisk({100, 100}, 4, 150);  // One lonely blob.
    Frame frame = c.Mono8(2.0, f);
    frame.sequence = f;
    ASSERT_TRUE((*tracker)->Process(frame, &obs).ok());
  }
  (*tracker)->Flush(&obs);
  ASSERT_EQ(obs.size(), 10u);
  for (size_t i = 0; i < obs.size(); ++i) {
    EXPECT_EQ(obs[i].frame_sequence, i);
    EXPECT_TRUE(obs[i].beads.empty());
  }
  EXPECT_EQ((*tracker)->summary().frames_identified, 0);
}

TEST(BeadTrackerTest, CreateValidatesStringAndOptions) {
  BeadString two;
  two.bead_distances_m = {0.3, 0.6};
  EXPECT_FALSE(BeadTracker::Create(two).ok());
  BeadString bad;
  bad.bead_distances_m = {0.3, 0.2, 0.6};
  EXPECT_FALSE(BeadTracker::Create(bad).ok());
  BeadString good;
  good.bead_distances_m = {0.3, 0.6, 0.9};
  TrackerOptions o;
  o.detector.min_area_px = 0;
  EXPECT_FALSE(BeadTracker::Create(good, o).ok());
  EXPECT_TRUE(BeadTracker::Create(good).ok());
}

}  // namespace
}  // namespace plumb::tracker
