// SPDX-License-Identifier: Apache-2.0
// The synthetic camera image: the bead string of a simulated scene drawn as projected spheres
// over a textured background, with motion blur over the exposure, static distractor blobs
// (lamps, reflective markers), occluding bars and sensor noise, in any PixelFormat of
// solver/frame.h.
//
// Beads: each pixel's ray (the exact inverse of the camera model, distortion included) is
// intersected with the bead's sphere; the coverage ramps over `edge_width_px` (anti-aliasing)
// and the bead is brightest at its centre (`bead_shading`). The ground-truth centre of a bead
// is the projection of its sphere's centre at mid-exposure (OpenCV convention, the centre of the
// top-left pixel is (0, 0)); the image disk's intensity-weighted centroid agrees with it to a few
// hundredths of a pixel (perspective and distortion make the disk slightly asymmetric).
//
// Rolling shutter (SimCamera::line_delay_ns > 0): row r is exposed line_delay_ns * r after row
// 0, whose exposure is centred at the frame's time; each row of a bead's disk shows the bead at
// that row's time (exact per-row rendering, blur samples shifted with the row). The ground-truth
// centre (ProjectRolling) is the projection at the time of the row it falls on.
//
// Speed: the background (texture, vignetting, distractors, occluders) is precomputed once per
// camera; a frame is a copy of it, the neighbourhood of each bead, and one pass of table-driven
// noise. See renderer_benchmark.cc.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "solver/dataset.h"
#include "solver/frame.h"
#include "solver/simulation/room.h"
#include "solver/simulation/scene.h"
#include "solver/status.h"

namespace plumb::synthetic {

struct RenderOptions {
  // Format of the delivered pixels (any of solver/frame.h).
  PixelFormat pixel_format = PixelFormat::kMono8;
  // Background: mean level (DN, 0..255), amplitude of its smooth texture (DN), the texture's
  // feature size (pixels), and the darkening at the image corners (fraction, 0..1).
  double background_level = 40.0;
  double texture_amplitude = 12.0;
  double texture_scale_px = 48.0;
  double vignetting = 0.25;
  // Colour of the background as RGB multipliers of its level (colour formats only).
  std::array<double, 3> background_tint{1.0, 1.0, 1.0};
  // Beads: level at the centre (DN), fraction by which the level drops towards the rim (0 = a
  // flat disk), colour (RGB multipliers), width of the anti-aliased edge (pixels).
  double bead_level = 220.0;
  double bead_shading = 0.35;
  std::array<double, 3> bead_color{1.0, 1.0, 1.0};
  double edge_width_px = 1.0;
  // Motion blur: average of `blur_samples` string positions over the exposure (off: one).
  bool motion_blur = true;
  int blur_samples = 8;
  // Sensor noise: sigma^2 = read_noise_dn^2 + shot_noise_gain * level (DN^2).
  double read_noise_dn = 2.0;
  double shot_noise_gain = 0.0;
  // Static bright blobs per camera at random places: count, radius range (pixels), level (DN).
  int distractor_count = 0;
  double distractor_min_radius_px = 3.0;
  double distractor_max_radius_px = 25.0;
  double distractor_level = 255.0;
  // Vertical bars in front of the scene per camera (a pole, a cable tray): count, width range
  // (pixels), level (DN). Beads behind them are marked occluded in the ground truth.
  int occluder_count = 0;
  double occluder_min_width_px = 20.0;
  double occluder_max_width_px = 80.0;
  double occluder_level = 15.0;
  // Seed of the texture, blobs, bars and noise (combined with the camera index).
  uint64_t seed = 1;

  Status Check() const;
};

// A vertical bar [x_min, x_max] (pixel coordinates) in front of everything.
struct Occluder {
  double x_min = 0.0;
  double x_max = 0.0;
};

// A static bright blob drawn into the background.
struct Distractor {
  double u = 0.0;
  double v = 0.0;
  double radius_px = 0.0;
};

struct RenderedFrame {
  Frame frame;  // Pixels; sequence and timestamps are left to the caller.
  // The beads at mid-exposure (exact centres, visibility including the occluders).
  std::vector<sim::BeadProjection> beads;
  sim::StringPose pose;
};

// Renders one camera. Create() precomputes its background. Render() may be called from one
// thread at a time per renderer (each camera's grab thread owns its renderer); renderers of
// different cameras are independent.
class CameraRenderer {
 public:
  static StatusOr<std::unique_ptr<CameraRenderer>> Create(const sim::SimCamera& camera,
                                                          const BeadString& string,
                                                          double bead_radius_m,
                                                          const RenderOptions& options,
                                                          int camera_index);

  // The frame whose exposure (`exposure_us`, centred at t_s seconds of scene time) sees the
  // string moving as `motion` says. `noise_index` selects the noise of this frame (use the frame
  // sequence number): equal arguments give equal images.
  RenderedFrame Render(const sim::StringMotion& motion, double t_s, double exposure_us,
                       uint64_t noise_index) const;

  // The visibility of beads at one pose, occluders included (no pixels).
  std::vector<sim::BeadProjection> Project(const sim::StringPose& pose) const;
  // A rolling shutter's truth: each bead projected at the time of the row it falls on (row 0's
  // exposure centred at t_s; `pose` is the string at t_s). A row time in another hanging keeps
  // the bead at `pose`. Equal to Project(pose) for a global shutter.
  std::vector<sim::BeadProjection> ProjectRolling(const sim::StringMotion& motion, double t_s,
                                                  const sim::StringPose& pose) const;

  const sim::SimCamera& camera() const { return camera_; }
  const RenderOptions& options() const { return options_; }
  const std::vector<Occluder>& occluders() const { return occluders_; }
  const std::vector<Distractor>& distractors() const { return distractors_; }
  // The noise-free background in the working layout (grey, RGB/BGR or Bayer; 1 or 3 bytes per
  // pixel), before any bead: for tests that subtract it.
  const std::vector<uint8_t>& background() const { return background_; }
  int channels() const { return channels_; }

 private:
  enum class Layout { kGrey, kRgb, kBgr, kBayerRggb };
  CameraRenderer() = default;
  void BuildBackground();
  struct BeadSample;
  // The image of bead `bead`'s sphere at time t_s; false when it cannot be projected.
  bool SampleBead(const sim::StringMotion& motion, double t_s, int bead, BeadSample* s) const;
  // The unit ray (camera frame) of every pixel of the box [x0, x0 + bw) x [y0, y0 + bh), row by
  // row: K inverted, then the distortion by Newton from the linearisation at `ref`.
  std::vector<Eigen::Vector3d> PixelRays(const BeadSample& ref, int x0, int y0, int bw,
                                         int bh) const;
  void DrawBead(const sim::StringMotion& motion, const std::vector<double>& times, int bead,
                uint8_t* pixels) const;
  void AddNoise(uint8_t* pixels, uint64_t noise_index) const;
  Frame ToFrame(std::vector<uint8_t> working) const;
  double OccluderCoverage(double x) const;
  // Channel (0 R, 1 G, 2 B) of an RGGB Bayer site.
  static int BayerChannel(int x, int y) {
    return (y & 1) == 0 ? ((x & 1) == 0 ? 0 : 1) : ((x & 1) == 0 ? 1 : 2);
  }

  sim::SimCamera camera_;
  BeadString string_;
  double bead_radius_m_ = 0.0;
  RenderOptions options_;
  int camera_index_ = 0;
  Layout layout_ = Layout::kGrey;
  int channels_ = 1;
  std::vector<uint8_t> background_;  // With distractors and occluders.
  std::vector<Occluder> occluders_;
  std::vector<Distractor> distractors_;
  std::array<int32_t, 256> sigma_fixed_{};  // Noise sigma per level, DN * 2^8.
};

// The sensor-noise table shared by all renderers: 2^22 standard normal draws * 2^12 (int16).
const std::vector<int16_t>& NoiseTable();

}  // namespace plumb::synthetic
