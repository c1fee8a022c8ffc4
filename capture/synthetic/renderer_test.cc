// SPDX-License-Identifier: Apache-2.0
// Tests of the synthetic renderer: rendered bead centroids against the projected sphere centres
// (with and without noise), visibility at the border, occluders, distractors, motion blur,
// pixel formats and determinism.
#include "capture/synthetic/renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "capture/synthetic/room_config.h"

namespace plumb::synthetic {
namespace {

struct Fixture {
  SyntheticRoom room;
  sim::SimulatedScene scene;
};

Fixture MakeFixture(int instants = 20) {
  StatusOr<SyntheticRoom> room = LoadRoom("default");
  EXPECT_TRUE(room.ok()) << room.status().ToString();
  Fixture f{std::move(room).value(), {}};
  f.room.scene.SetNumInstantsPerHanging(instants);
  StatusOr<sim::SimulatedScene> scene = sim::SimulateScene(f.room.scene);
  EXPECT_TRUE(scene.ok()) << scene.status().ToString();
  f.scene = std::move(scene).value();
  return f;
}

RenderOptions Quiet(RenderOptions o) {
  o.read_noise_dn = 0.0;
  o.shot_noise_gain = 0.0;
  o.distractor_count = 0;
  o.motion_blur = false;
  return o;
}

std::unique_ptr<CameraRenderer> MakeRenderer(const Fixture& f, int camera,
                                             const RenderOptions& options) {
  StatusOr<std::unique_ptr<CameraRenderer>> r = CameraRenderer::Create(
      f.scene.cameras[camera], f.room.scene.string, f.room.scene.bead_radius_m, options, camera);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return std::move(r).value();
}

struct Centroid {
  Eigen::Vector2d uv{0, 0};
  double signal = 0.0;    // Sum of (image - background) in the window.
  double sigma_px = 0.0;  // Predicted standard deviation of each coordinate from the noise.
};

// Background-subtracted, intensity-weighted centroid in a window around `guess`.
Centroid MeasureCentroid(const Frame& frame, const std::vector<uint8_t>& background,
                         const Eigen::Vector2d& guess, double radius, double noise_sigma) {
  Centroid c;
  const ImageView& im = frame.image;
  double sx = 0, sy = 0, s = 0;
  std::vector<std::pair<Eigen::Vector2d, double>> samples;
  for (int y = std::max(0, static_cast<int>(guess.y() - radius));
       y <= std::min(im.height - 1, static_cast<int>(guess.y() + radius)); ++y) {
    for (int x = std::max(0, static_cast<int>(guess.x() - radius));
         x <= std::min(im.width - 1, static_cast<int>(guess.x() + radius)); ++x) {
      if (std::hypot(x - guess.x(), y - guess.y()) > radius) continue;
      const double d =
          static_cast<double>(im.Row(y)[x]) - background[static_cast<size_t>(y) * im.width + x];
      sx += d * x;
      sy += d * y;
      s += d;
      samples.push_back({Eigen::Vector2d(x, y), d});
    }
  }
  c.uv = Eigen::Vector2d(sx / s, sy / s);
  c.signal = s;
  double spread = 0;
  for (const auto& [p, d] : samples) spread += (p.x() - c.uv.x()) * (p.x() - c.uv.x());
  // var(cx) = sigma^2 sum (x - cx)^2 / S^2 for independent pixel noise.
  c.sigma_px = noise_sigma * std::sqrt(spread) / s;
  return c;
}

// Worst centroid error over the isolated, fully visible beads of three cameras.
double WorstCentroidError(const Fixture& f, const RenderOptions& options, int* measured) {
  double worst = 0.0;
  for (int cam : {0, 3, 6}) {
    auto r = MakeRenderer(f, cam, options);
    for (const sim::SimInstant& instant : f.scene.instants) {
      const RenderedFrame out = r->Render(*f.scene.motion, instant.time_s, 0.0, 0);
      EXPECT_EQ(out.frame.image.width, 1280);
      EXPECT_EQ(out.frame.image.format, PixelFormat::kMono8);
      for (size_t b = 0; b < out.beads.size(); ++b) {
        const sim::BeadProjection& p = out.beads[b];
        // The renderer's truth is the simulator's truth.
        EXPECT_NEAR((p.uv - instant.cameras[cam].beads[b].uv).norm(), 0.0, 1e-9);
        if (!p.visible() || p.uv.x() < 20 || p.uv.y() < 20 || p.uv.x() > 1260 || p.uv.y() > 1004) {
          continue;
        }
        bool crowded = false;  // Another bead inside the window.
        for (size_t o = 0; o < out.beads.size(); ++o) {
          crowded |= o != b && (out.beads[o].uv - p.uv).norm() < 3.0 * p.radius_px + 6.0;
        }
        if (crowded) continue;
        const Centroid c =
            MeasureCentroid(out.frame, r->background(), p.uv, p.radius_px + 4.0, 0.0);
        EXPECT_GT(c.signal, 100.0);
        worst = std::max(worst, (c.uv - p.uv).norm());
        ++*measured;
      }
    }
  }
  return worst;
}

TEST(RendererTest, NoiselessCentroidsMatchProjectedCentres) {
  const Fixture f = MakeFixture();
  // Flat background: image - background is exactly the bead's light, so only the renderer's own
  // error remains (perspective and distortion make the disk slightly asymmetric, by
  // ~f (r / depth)^2 tan(angle) ~ 0.02 px; 8-bit rounding adds ~0.003 px).
  RenderOptions flat = Quiet(f.room.render);
  flat.texture_amplitude = 0.0;
  flat.vignetting = 0.0;
  int measured = 0;
  const double flat_worst = WorstCentroidError(f, flat, &measured);
  EXPECT_GT(measured, 150);
  EXPECT_LT(flat_worst, 0.03);
  // Textured background: the bead hides it, so image - background = light - coverage *
  // background, and the background's gradient g (DN/px) over the disk biases the centroid by
  // about g / signal * radius^2 / 4 (~0.05 px here, 12 DN texture over 48 px, 180 DN beads).
  const RenderOptions& o = f.room.render;
  const double gradient = o.texture_amplitude / (0.5 * o.texture_scale_px) +
                          o.background_level * o.vignetting * 2.0 / 820.0;
  const double radius = 1300.0 * f.room.scene.bead_radius_m / 1.5;  // Nearest beads.
  const double bias = gradient / (o.bead_level - o.background_level) * radius * radius / 4.0;
  measured = 0;
  const double textured_worst = WorstCentroidError(f, Quiet(f.room.render), &measured);
  EXPECT_LT(textured_worst, 0.03 + 2.0 * bias) << "bias estimate " << bias;
  RecordProperty("flat_worst_px", std::to_string(flat_worst));
  RecordProperty("textured_worst_px", std::to_string(textured_worst));
}

TEST(RendererTest, NoisyCentroidsMatchWithinTheNoiseBound) {
  const Fixture f = MakeFixture(10);
  RenderOptions o = f.room.render;
  o.read_noise_dn = 4.0;
  o.shot_noise_gain = 0.0;
  o.distractor_count = 0;
  o.motion_blur = false;
  o.texture_amplitude = 0.0;
  o.vignetting = 0.0;
  auto r = MakeRenderer(f, 1, o);
  int measured = 0;
  for (const sim::SimInstant& instant : f.scene.instants) {
    const RenderedFrame out = r->Render(*f.scene.motion, instant.time_s, 0.0, instant.id.value());
    for (const sim::BeadProjection& p : out.beads) {
      if (!p.visible() || p.uv.x() < 20 || p.uv.y() < 20 || p.uv.x() > 1260 || p.uv.y() > 1004) {
        continue;
      }
      const Centroid c = MeasureCentroid(out.frame, r->background(), p.uv, p.radius_px + 4.0, 4.0);
      // Model error (0.03 px) plus 5 standard deviations of the noise-induced error.
      const double bound = 0.03 + 5.0 * std::sqrt(2.0) * c.sigma_px;
      EXPECT_LT((c.uv - p.uv).norm(), bound) << "sigma " << c.sigma_px;
      ++measured;
    }
  }
  EXPECT_GT(measured, 30);
}

TEST(RendererTest, BeadAtTheBorderIsDrawnPartlyAndFlaggedByItsCentre) {
  const Fixture f = MakeFixture(1);
  sim::SimCamera camera = f.scene.cameras[0];
  // Shift the principal point so that the string's beads cross the left border.
  const sim::StringPose pose = f.scene.motion->PoseAt(0.0);
  const Eigen::Vector2d first =
      sim::ProjectToCamera(camera, sim::BeadInWorld(pose, f.room.scene.string, 0)).uv;
  camera.intrinsics.cx -= first.x() + 0.2;  // Bead 0's centre now at u = -0.2: still inside.
  StatusOr<std::unique_ptr<CameraRenderer>> r = CameraRenderer::Create(
      camera, f.room.scene.string, f.room.scene.bead_radius_m, Quiet(f.room.render), 0);
  ASSERT_TRUE(r.ok());
  RenderedFrame out = (*r)->Render(*f.scene.motion, 0.0, 0.0, 0);
  EXPECT_NEAR(out.beads[0].uv.x(), -0.2, 1e-6);
  EXPECT_TRUE(out.beads[0].in_image);
  // Its right half lies in the image: pixels near the border are bright.
  const int v = static_cast<int>(std::lround(out.beads[0].uv.y()));
  EXPECT_GT(out.frame.image.Row(v)[0] - (*r)->background()[static_cast<size_t>(v) * 1280], 100);
  camera.intrinsics.cx -= 0.5;  // Now at u = -0.7: outside.
  r = CameraRenderer::Create(camera, f.room.scene.string, f.room.scene.bead_radius_m,
                             Quiet(f.room.render), 0);
  ASSERT_TRUE(r.ok());
  out = (*r)->Render(*f.scene.motion, 0.0, 0.0, 0);
  EXPECT_FALSE(out.beads[0].in_image);
  EXPECT_FALSE(out.beads[0].visible());
  EXPECT_GT(out.frame.image.Row(v)[0] - (*r)->background()[static_cast<size_t>(v) * 1280], 50);
}

TEST(RendererTest, OccludersHideBeadsAndMarkThem) {
  Fixture f = MakeFixture(1);
  RenderOptions o = Quiet(f.room.render);
  o.occluder_count = 1;
  o.occluder_min_width_px = 2000;  // Covers the whole image.
  o.occluder_max_width_px = 2000;
  auto r = MakeRenderer(f, 2, o);
  ASSERT_EQ(r->occluders().size(), 1u);
  const RenderedFrame out = r->Render(*f.scene.motion, 0.0, 0.0, 0);
  for (const sim::BeadProjection& p : out.beads) {
    ASSERT_TRUE(p.in_image);
    EXPECT_TRUE(p.occluded);
    const int u = static_cast<int>(std::lround(p.uv.x())),
              v = static_cast<int>(std::lround(p.uv.y()));
    EXPECT_EQ(out.frame.image.Row(v)[u], static_cast<uint8_t>(o.occluder_level));
  }
}

TEST(RendererTest, DistractorsAreBrightBlobsInTheBackground) {
  Fixture f = MakeFixture(1);
  RenderOptions o = Quiet(f.room.render);
  o.distractor_count = 3;
  auto r = MakeRenderer(f, 0, o);
  ASSERT_EQ(r->distractors().size(), 3u);
  for (const Distractor& d : r->distractors()) {
    const int u = static_cast<int>(std::lround(d.u)), v = static_cast<int>(std::lround(d.v));
    EXPECT_GE(r->background()[static_cast<size_t>(v) * 1280 + u], 250);
  }
}

TEST(RendererTest, MotionBlurSpreadsTheBeadAlongItsPath) {
  Fixture f = MakeFixture(1);
  RenderOptions sharp = Quiet(f.room.render);
  RenderOptions blurred = sharp;
  blurred.motion_blur = true;
  blurred.blur_samples = 16;
  auto a = MakeRenderer(f, 0, sharp);
  auto b = MakeRenderer(f, 0, blurred);
  // Find a time where the lowest bead moves fast (bottom of the swing) in camera 0.
  double best_t = 0, best_speed = 0;
  for (int i = 0; i < 200; ++i) {  // t = 0, 0.01, ..., 1.99 s.
    const double t = 0.01 * i;
    const double speed = (a->Project(f.scene.motion->PoseAt(t + 0.001))[3].uv -
                          a->Project(f.scene.motion->PoseAt(t))[3].uv)
                             .norm();
    if (speed > best_speed) {
      best_speed = speed;
      best_t = t;
    }
  }
  ASSERT_GT(best_speed, 0.5);        // > 500 px/s.
  const double exposure_us = 10000;  // 10 ms: a streak of > 5 px.
  const RenderedFrame s = a->Render(*f.scene.motion, best_t, exposure_us, 0);
  const RenderedFrame m = b->Render(*f.scene.motion, best_t, exposure_us, 0);
  const sim::BeadProjection& p = m.beads[3];
  auto peak = [&](const Frame& frame, const std::vector<uint8_t>& bg) {
    const int u = static_cast<int>(std::lround(p.uv.x())),
              v = static_cast<int>(std::lround(p.uv.y()));
    return frame.image.Row(v)[u] - bg[static_cast<size_t>(v) * 1280 + u];
  };
  // Same light spread over a longer streak: a dimmer core, the same centroid (the exposure is
  // centred on the truth and the motion is nearly uniform over 10 ms).
  EXPECT_LT(peak(m.frame, b->background()), peak(s.frame, a->background()));
  const Centroid cs = MeasureCentroid(s.frame, a->background(), p.uv, p.radius_px + 4, 0);
  const Centroid cm = MeasureCentroid(m.frame, b->background(), p.uv, p.radius_px + 12, 0);
  EXPECT_NEAR(cm.signal, cs.signal, 0.05 * cs.signal);
  EXPECT_LT((cm.uv - p.uv).norm(), 0.1 * best_speed * 10.0 + 0.05);
}

// Rolling shutter, 25 us per row (25.6 ms over 1024 rows): each row shows the bead at its own
// time. The truth (ProjectRolling) is the bead at the time of the row it falls on, far (> 5 px)
// from where a global shutter would see it, and the rendered disk's centroid is on it as exactly
// as a global shutter's centroid is on its truth at that same time (the disk is sheared by the
// motion during its own rows, which moves its centroid by far less than 0.01 px).
TEST(RendererTest, RollingShutterDrawsEachRowAtItsTime) {
  Fixture f = MakeFixture(1);
  RenderOptions flat = Quiet(f.room.render);
  flat.texture_amplitude = 0.0;
  flat.vignetting = 0.0;
  auto global = MakeRenderer(f, 0, flat);
  sim::SimCamera rolling_camera = f.scene.cameras[0];
  rolling_camera.line_delay_ns = 25000.0;
  StatusOr<std::unique_ptr<CameraRenderer>> created = CameraRenderer::Create(
      rolling_camera, f.room.scene.string, f.room.scene.bead_radius_m, flat, 0);
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  const CameraRenderer& rolling = **created;
  const sim::StringMotion& motion = *f.scene.motion;
  int measured = 0;
  double worst_shift = 0.0, worst_excess = 0.0;
  for (int i = 0; i < 17; ++i) {  // t = 0.3, 0.4, ..., 1.9 s.
    const double t = 0.3 + 0.1 * i;
    const std::vector<sim::BeadProjection> at_t = global->Project(motion.PoseAt(t));
    const RenderedFrame r = rolling.Render(motion, t, 0.0, 0);
    for (size_t b = 0; b < r.beads.size(); ++b) {
      const sim::BeadProjection& p = r.beads[b];
      if (!p.visible() || p.uv.x() < 20 || p.uv.y() < 20 || p.uv.x() > 1260 || p.uv.y() > 1004) {
        continue;
      }
      bool crowded = false;
      for (size_t o = 0; o < r.beads.size(); ++o) {
        crowded |= o != b && (r.beads[o].uv - p.uv).norm() < 3.0 * p.radius_px + 6.0;
      }
      if (crowded) continue;
      // The truth is the bead at its row's time.
      const double row_time = t + 25e-6 * p.uv.y();
      const RenderedFrame g = global->Render(motion, row_time, 0.0, 0);
      ASSERT_NEAR((g.beads[b].uv - p.uv).norm(), 0.0, 1e-3);
      worst_shift = std::max(worst_shift, (p.uv - at_t[b].uv).norm());
      const Centroid cr =
          MeasureCentroid(r.frame, rolling.background(), p.uv, p.radius_px + 4.0, 0.0);
      const Centroid cg =
          MeasureCentroid(g.frame, global->background(), p.uv, p.radius_px + 4.0, 0.0);
      worst_excess = std::max(worst_excess, (cr.uv - p.uv).norm() - (cg.uv - g.beads[b].uv).norm());
      ++measured;
    }
  }
  EXPECT_GT(measured, 20);
  EXPECT_GT(worst_shift, 5.0);    // The rolling shutter matters here.
  EXPECT_LT(worst_excess, 0.01);  // And is drawn as exactly as a global shutter.
  RecordProperty("rolling_shift_px", std::to_string(worst_shift));
  RecordProperty("rolling_excess_px", std::to_string(worst_excess));
  std::printf(
      "rolling shutter: %d beads, largest shift %.2f px, centroid error beyond the global "
      "shutter's %.5f px\n",
      measured, worst_shift, worst_excess);
}

// Motion blur is centred on the frame's time (mid-exposure): a 10 ms exposure's centroid stays
// where the sharp frame's is, to the curvature of the path over 5 ms.
TEST(RendererTest, MotionBlurIsCentredOnMidExposure) {
  Fixture f = MakeFixture(1);
  RenderOptions sharp = Quiet(f.room.render);
  sharp.texture_amplitude = 0.0;
  sharp.vignetting = 0.0;
  RenderOptions blurred = sharp;
  blurred.motion_blur = true;
  blurred.blur_samples = 64;
  auto a = MakeRenderer(f, 0, sharp);
  auto b = MakeRenderer(f, 0, blurred);
  const sim::StringMotion& motion = *f.scene.motion;
  const double exposure_s = 0.01;
  int measured = 0;
  double worst = 0.0, worst_bound = 0.0;
  for (int i = 0; i < 17; ++i) {  // t = 0.3, 0.4, ..., 1.9 s.
    const double t = 0.3 + 0.1 * i;
    const RenderedFrame s = a->Render(motion, t, 0.0, 0);
    const RenderedFrame m = b->Render(motion, t, exposure_s * 1e6, 0);
    const sim::BeadProjection& p = m.beads[3];
    if (!p.visible() || p.uv.x() < 40 || p.uv.y() < 40 || p.uv.x() > 1240 || p.uv.y() > 984) {
      continue;
    }
    // The path's mean over the exposure is off its middle by its curvature: |a| T^2 / 24.
    const Eigen::Vector2d before = a->Project(motion.PoseAt(t - 0.5 * exposure_s))[3].uv;
    const Eigen::Vector2d after = a->Project(motion.PoseAt(t + 0.5 * exposure_s))[3].uv;
    const double streak = (after - before).norm();
    const double curvature = (before + after - 2.0 * p.uv).norm() / 0.25;  // |a| (T/2)^2 * 4.
    const double bound = curvature / 24.0 * 4.0 + 0.01;
    const Centroid cs = MeasureCentroid(s.frame, a->background(), p.uv, p.radius_px + 4, 0);
    const Centroid cm =
        MeasureCentroid(m.frame, b->background(), p.uv, p.radius_px + 4 + streak, 0);
    const double off = (cm.uv - cs.uv).norm();
    EXPECT_LT(off, bound) << "t " << t << " streak " << streak << " px";
    worst = std::max(worst, off);
    worst_bound = std::max(worst_bound, bound);
    ++measured;
  }
  EXPECT_GT(measured, 5);
  std::printf(
      "blur 10 ms: %d frames, blurred centroid - sharp centroid at most %.4f px "
      "(bound %.4f)\n",
      measured, worst, worst_bound);
}

TEST(RendererTest, PixelFormatsCarryTheSameScene) {
  Fixture f = MakeFixture(1);
  RenderOptions o = Quiet(f.room.render);
  o.bead_color = {1.0, 0.5, 0.25};
  o.background_tint = {0.5, 1.0, 1.0};
  const RenderedFrame mono = MakeRenderer(f, 0, o)->Render(*f.scene.motion, 0.0, 0.0, 0);
  const sim::BeadProjection& p = mono.beads[1];
  const int u = static_cast<int>(std::lround(p.uv.x())),
            v = static_cast<int>(std::lround(p.uv.y()));
  const int bead = mono.frame.image.Row(v)[u];
  ASSERT_GT(bead, 150);
  for (PixelFormat format : {PixelFormat::kRgb8, PixelFormat::kBgr8, PixelFormat::kBayerRggb8,
                             PixelFormat::kYuyv, PixelFormat::kMono16}) {
    o.pixel_format = format;
    const RenderedFrame out = MakeRenderer(f, 0, o)->Render(*f.scene.motion, 0.0, 0.0, 0);
    const ImageView& im = out.frame.image;
    ASSERT_TRUE(im.Check().ok()) << PixelFormatName(format);
    EXPECT_EQ(im.format, format);
    const uint8_t* row = im.Row(v);
    switch (format) {
      case PixelFormat::kRgb8:
        EXPECT_NEAR(row[3 * u], bead * 1.0, 2);
        EXPECT_NEAR(row[3 * u + 1], bead * 0.5, 2);
        EXPECT_NEAR(row[3 * u + 2], bead * 0.25, 2);
        break;
      case PixelFormat::kBgr8:
        EXPECT_NEAR(row[3 * u], bead * 0.25, 2);
        EXPECT_NEAR(row[3 * u + 2], bead * 1.0, 2);
        break;
      case PixelFormat::kBayerRggb8: {
        const int ue = u & ~1, ve = v & ~1;  // The R site of the 2x2 cell.
        const double expected_r = mono.frame.image.Row(ve)[ue] * 1.0;
        EXPECT_NEAR(im.Row(ve)[ue], expected_r, 2);
        EXPECT_NEAR(im.Row(ve)[ue + 1], mono.frame.image.Row(ve)[ue + 1] * 0.5, 2);
        EXPECT_NEAR(im.Row(ve + 1)[ue + 1], mono.frame.image.Row(ve + 1)[ue + 1] * 0.25, 2);
        break;
      }
      case PixelFormat::kYuyv: {
        const double luma = 0.299 * bead + 0.587 * bead * 0.5 + 0.114 * bead * 0.25;
        EXPECT_NEAR(row[2 * u], luma, 3);
        break;
      }
      case PixelFormat::kMono16:
        EXPECT_EQ(row[2 * u + 1], bead);
        break;
      default:
        break;
    }
  }
  o.pixel_format = PixelFormat::kYuyv;
  sim::SimCamera odd = f.scene.cameras[0];
  odd.info.width = 1279;
  EXPECT_FALSE(CameraRenderer::Create(odd, f.room.scene.string, 0.01, o, 0).ok());
}

TEST(RendererTest, NoiseHasTheConfiguredSigmaAndIsDeterministic) {
  Fixture f = MakeFixture(1);
  RenderOptions o = Quiet(f.room.render);
  o.read_noise_dn = 3.0;
  auto r = MakeRenderer(f, 4, o);
  const RenderedFrame a = r->Render(*f.scene.motion, 0.0, 0.0, 7);
  const RenderedFrame b = r->Render(*f.scene.motion, 0.0, 0.0, 7);
  const RenderedFrame c = r->Render(*f.scene.motion, 0.0, 0.0, 8);
  const ImageView& im = a.frame.image;
  double sum = 0, sum_sq = 0;
  int n = 0, same = 0, differ = 0;
  // A band of rows away from the beads (top of the image: the ceiling).
  for (int y = 0; y < 100; ++y) {
    for (int x = 0; x < im.width; ++x) {
      const double bg = r->background()[static_cast<size_t>(y) * im.width + x];
      if (bg < 15) continue;  // Clipping at 0 would bias the estimate.
      const double d = im.Row(y)[x] - bg;
      sum += d;
      sum_sq += d * d;
      ++n;
      same += a.frame.image.Row(y)[x] == b.frame.image.Row(y)[x];
      differ += a.frame.image.Row(y)[x] != c.frame.image.Row(y)[x];
    }
  }
  ASSERT_GT(n, 50000);
  // Rounding to integers adds 1/12 DN^2 of variance.
  const double expected = std::sqrt(9.0 + 1.0 / 12.0);
  EXPECT_NEAR(std::sqrt(sum_sq / n - (sum / n) * (sum / n)), expected, 0.05 * expected);
  EXPECT_NEAR(sum / n, 0.0, 0.05);
  EXPECT_EQ(same, n);
  EXPECT_GT(differ, n / 2);
}

TEST(RendererTest, CheckRefusesBadOptions) {
  RenderOptions o;
  EXPECT_TRUE(o.Check().ok());
  o.blur_samples = 0;
  EXPECT_NE(o.Check().message().find("blur_samples"), std::string::npos);
  o = RenderOptions();
  o.bead_level = 300;
  EXPECT_FALSE(o.Check().ok());
  o = RenderOptions();
  o.edge_width_px = 0;
  EXPECT_NE(o.Check().message().find("edge_width_px"), std::string::npos);
}

}  // namespace
}  // namespace plumb::synthetic
