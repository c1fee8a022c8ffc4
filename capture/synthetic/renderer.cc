// SPDX-License-Identifier: Apache-2.0
// Rendering of synthetic camera frames: background, beads as projected spheres, blur, noise.
#include "capture/synthetic/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>

#include "solver/simulation/random.h"

namespace plumb::synthetic {
namespace {

constexpr int kNoiseTableBits = 22;

uint8_t ToByte(double v) { return static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

double SmoothStep(double t) { return t * t * (3.0 - 2.0 * t); }

// Smooth value noise in [-1, 1] on a grid of `spacing` pixels.
class ValueNoise {
 public:
  ValueNoise(int width, int height, double spacing, std::mt19937_64& rng)
      : spacing_(spacing),
        cols_(static_cast<int>(width / spacing) + 3),
        rows_(static_cast<int>(height / spacing) + 3),
        values_(static_cast<size_t>(cols_) * rows_) {
    for (double& v : values_) v = sim::Uniform(rng, -1.0, 1.0);
  }
  double At(double x, double y) const {
    const double gx = x / spacing_, gy = y / spacing_;
    const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
    const double fx = SmoothStep(gx - ix), fy = SmoothStep(gy - iy);
    auto v = [&](int c, int r) { return values_[static_cast<size_t>(r) * cols_ + c]; };
    const double top = v(ix, iy) * (1 - fx) + v(ix + 1, iy) * fx;
    const double bottom = v(ix, iy + 1) * (1 - fx) + v(ix + 1, iy + 1) * fx;
    return top * (1 - fy) + bottom * fy;
  }

 private:
  double spacing_;
  int cols_, rows_;
  std::vector<double> values_;
};

// The distortion of normalized coordinates and its Jacobian (OpenCV model, camera_model.h).
void DistortWithJacobian(const std::array<double, kNumDistortionParams>& d, double x, double y,
                         double* xd, double* yd, Eigen::Matrix2d* jacobian) {
  const double k1 = d[kK1], k2 = d[kK2], p1 = d[kP1], p2 = d[kP2], k3 = d[kK3];
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double d_radial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
  *xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  *yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  if (jacobian != nullptr) {
    (*jacobian)(0, 0) = radial + 2.0 * x * x * d_radial + 2.0 * p1 * y + 6.0 * p2 * x;
    (*jacobian)(0, 1) = 2.0 * x * y * d_radial + 2.0 * p1 * x + 2.0 * p2 * y;
    (*jacobian)(1, 0) = 2.0 * x * y * d_radial + 2.0 * p1 * x + 2.0 * p2 * y;
    (*jacobian)(1, 1) = radial + 2.0 * y * y * d_radial + 6.0 * p1 * y + 2.0 * p2 * x;
  }
}

}  // namespace

const std::vector<int16_t>& NoiseTable() {
  static const std::vector<int16_t>* table = [] {
    auto* t = new std::vector<int16_t>(size_t{1} << kNoiseTableBits);
    std::mt19937_64 rng(0x5eed0fa11ULL);
    std::normal_distribution<double> normal(0.0, 4096.0);
    for (int16_t& v : *t) v = static_cast<int16_t>(std::clamp(normal(rng), -32767.0, 32767.0));
    return t;
  }();
  return *table;
}

Status RenderOptions::Check() const {
  auto level_ok = [](double v) { return std::isfinite(v) && v >= 0.0 && v <= 255.0; };
  if (!level_ok(background_level) || !level_ok(bead_level) || !level_ok(distractor_level) ||
      !level_ok(occluder_level)) {
    return InvalidArgument("render: levels must be in [0, 255] DN");
  }
  if (!(texture_amplitude >= 0.0 && texture_amplitude <= 255.0)) {
    return InvalidArgument("render: texture_amplitude must be in [0, 255] DN");
  }
  if (!(texture_scale_px >= 1.0) || !std::isfinite(texture_scale_px)) {
    return InvalidArgument("render: texture_scale_px must be >= 1 pixel");
  }
  if (!(vignetting >= 0.0 && vignetting <= 1.0)) {
    return InvalidArgument("render: vignetting must be in [0, 1]");
  }
  if (!(bead_shading >= 0.0 && bead_shading <= 1.0)) {
    return InvalidArgument("render: bead_shading must be in [0, 1]");
  }
  for (int c = 0; c < 3; ++c) {
    if (!(bead_color[c] >= 0.0 && bead_color[c] <= 1.0) ||
        !(background_tint[c] >= 0.0 && background_tint[c] <= 1.0)) {
      return InvalidArgument("render: bead_color and background_tint entries must be in [0, 1]");
    }
  }
  if (!(edge_width_px > 0.0 && edge_width_px <= 20.0)) {
    return InvalidArgument("render: edge_width_px must be in (0, 20] pixels");
  }
  if (blur_samples < 1 || blur_samples > 64) {
    return InvalidArgument("render: blur_samples must be in 1..64");
  }
  if (!(read_noise_dn >= 0.0 && read_noise_dn <= 100.0) ||
      !(shot_noise_gain >= 0.0 && shot_noise_gain <= 100.0)) {
    return InvalidArgument("render: read_noise_dn and shot_noise_gain must be in [0, 100]");
  }
  if (distractor_count < 0 || distractor_count > 1000 || occluder_count < 0 ||
      occluder_count > 100) {
    return InvalidArgument("render: distractor_count must be in 0..1000, occluder_count 0..100");
  }
  if (!(distractor_min_radius_px > 0.0 && distractor_max_radius_px >= distractor_min_radius_px)) {
    return InvalidArgument("render: need 0 < distractor_min_radius_px <= distractor_max_radius_px");
  }
  if (!(occluder_min_width_px > 0.0 && occluder_max_width_px >= occluder_min_width_px)) {
    return InvalidArgument("render: need 0 < occluder_min_width_px <= occluder_max_width_px");
  }
  return Status::Ok();
}

StatusOr<std::unique_ptr<CameraRenderer>> CameraRenderer::Create(const sim::SimCamera& camera,
                                                                 const BeadString& string,
                                                                 double bead_radius_m,
                                                                 const RenderOptions& options,
                                                                 int camera_index) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  if (camera.info.width < 2 || camera.info.height < 2) {
    return InvalidArgument("camera '" + camera.info.id + "': image size must be positive");
  }
  std::unique_ptr<CameraRenderer> r(new CameraRenderer());
  r->camera_ = camera;
  r->string_ = string;
  r->bead_radius_m_ = bead_radius_m;
  r->options_ = options;
  r->camera_index_ = camera_index;
  switch (options.pixel_format) {
    case PixelFormat::kMono8:
    case PixelFormat::kMono16:
      r->layout_ = Layout::kGrey;
      break;
    case PixelFormat::kRgb8:
    case PixelFormat::kYuyv:
      r->layout_ = Layout::kRgb;
      break;
    case PixelFormat::kBgr8:
      r->layout_ = Layout::kBgr;
      break;
    case PixelFormat::kBayerRggb8:
      r->layout_ = Layout::kBayerRggb;
      break;
  }
  if (options.pixel_format == PixelFormat::kYuyv && camera.info.width % 2 != 0) {
    return InvalidArgument("camera '" + camera.info.id + "': YUYV needs an even width, got " +
                           std::to_string(camera.info.width));
  }
  r->channels_ = (r->layout_ == Layout::kRgb || r->layout_ == Layout::kBgr) ? 3 : 1;
  for (int v = 0; v < 256; ++v) {
    const double sigma =
        std::sqrt(options.read_noise_dn * options.read_noise_dn + options.shot_noise_gain * v);
    r->sigma_fixed_[v] = static_cast<int32_t>(std::lround(std::min(sigma, 120.0) * 256.0));
  }
  r->BuildBackground();
  return r;
}

double CameraRenderer::OccluderCoverage(double x) const {
  double coverage = 0.0;
  for (const Occluder& o : occluders_) {
    const double inside = std::min(x - o.x_min, o.x_max - x);
    coverage = std::max(coverage, std::clamp(inside / options_.edge_width_px + 0.5, 0.0, 1.0));
  }
  return coverage;
}

void CameraRenderer::BuildBackground() {
  const int w = camera_.info.width, h = camera_.info.height;
  std::mt19937_64 rng =
      sim::MakeRng(options_.seed, sim::RandomStream::kRender, static_cast<uint64_t>(camera_index_));
  const ValueNoise coarse(w, h, options_.texture_scale_px, rng);
  const ValueNoise fine(w, h, std::max(1.0, options_.texture_scale_px / 2.0), rng);
  for (int i = 0; i < options_.distractor_count; ++i) {
    Distractor d;
    d.u = sim::Uniform(rng, 0.0, w - 1.0);
    d.v = sim::Uniform(rng, 0.0, h - 1.0);
    d.radius_px = sim::Uniform(
        rng, options_.distractor_min_radius_px,
        std::max(options_.distractor_max_radius_px, options_.distractor_min_radius_px + 1e-9));
    distractors_.push_back(d);
  }
  for (int i = 0; i < options_.occluder_count; ++i) {
    const double width = sim::Uniform(
        rng, options_.occluder_min_width_px,
        std::max(options_.occluder_max_width_px, options_.occluder_min_width_px + 1e-9));
    const double x = sim::Uniform(rng, 0.0, w - 1.0);
    occluders_.push_back(Occluder{x - 0.5 * width, x + 0.5 * width});
  }
  const double cx = 0.5 * (w - 1), cy = 0.5 * (h - 1);
  const double r_max2 = cx * cx + cy * cy;
  background_.assign(static_cast<size_t>(w) * h * channels_, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double texture = (coarse.At(x, y) + 0.5 * fine.At(x, y)) / 1.5;
      const double r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / r_max2;
      double level = (options_.background_level + options_.texture_amplitude * texture) *
                     (1.0 - options_.vignetting * r2);
      for (const Distractor& d : distractors_) {
        const double dist = std::hypot(x - d.u, y - d.v);
        if (dist > 3.0 * d.radius_px + 3.0) continue;
        // A flat bright core with a soft edge, and a faint glow around it.
        const double core =
            std::clamp(0.5 - (dist - d.radius_px) / options_.edge_width_px, 0.0, 1.0);
        const double glow =
            0.25 * std::exp(-std::pow(
                       std::max(0.0, dist - d.radius_px) / std::max(1.0, 0.5 * d.radius_px), 2.0));
        level = level * (1.0 - core) + options_.distractor_level * core +
                glow * (1.0 - core) * (options_.distractor_level - level);
      }
      const double occluded = occluders_.empty() ? 0.0 : OccluderCoverage(x);
      uint8_t* px = &background_[(static_cast<size_t>(y) * w + x) * channels_];
      auto channel_value = [&](int c) {
        const double v = level * options_.background_tint[c];
        return v * (1.0 - occluded) + options_.occluder_level * occluded;
      };
      switch (layout_) {
        case Layout::kGrey:
          px[0] = ToByte(level * (1.0 - occluded) + options_.occluder_level * occluded);
          break;
        case Layout::kRgb:
          for (int c = 0; c < 3; ++c) px[c] = ToByte(channel_value(c));
          break;
        case Layout::kBgr:
          for (int c = 0; c < 3; ++c) px[2 - c] = ToByte(channel_value(c));
          break;
        case Layout::kBayerRggb:
          px[0] = ToByte(channel_value(BayerChannel(x, y)));
          break;
      }
    }
  }
}

std::vector<sim::BeadProjection> CameraRenderer::Project(const sim::StringPose& pose) const {
  std::vector<sim::BeadProjection> beads =
      sim::ProjectString(camera_, pose, string_, bead_radius_m_);
  for (sim::BeadProjection& b : beads) {
    if (!b.in_image) continue;
    for (const Occluder& o : occluders_) {
      if (b.uv.x() >= o.x_min && b.uv.x() <= o.x_max) b.occluded = true;
    }
  }
  return beads;
}

std::vector<sim::BeadProjection> CameraRenderer::ProjectRolling(const sim::StringMotion& motion,
                                                                double t_s,
                                                                const sim::StringPose& pose) const {
  std::vector<sim::BeadProjection> beads = Project(pose);
  const double line_delay_s = camera_.line_delay_ns * 1e-9;
  if (!(line_delay_s > 0.0)) return beads;
  for (size_t b = 0; b < beads.size(); ++b) {
    // The row a bead falls on depends on the row's time: a fixed point, found in a few steps
    // (a bead moves far less than a row in a row's delay).
    double row = beads[b].uv.y();
    for (int it = 0; it < 4 && beads[b].projectable; ++it) {
      const sim::StringPose at = motion.PoseAt(t_s + line_delay_s * row);
      if (at.hanging != pose.hanging) break;
      beads[b] = Project(at)[b];
      row = beads[b].uv.y();
    }
  }
  return beads;
}

struct CameraRenderer::BeadSample {
  Eigen::Vector3d center;  // Sphere centre, camera frame.
  Eigen::Vector2d uv;
  double reach_px = 0.0;  // Half size of the box that holds its image.
};

bool CameraRenderer::SampleBead(const sim::StringMotion& motion, double t_s, int bead,
                                BeadSample* s) const {
  const CameraIntrinsics& k = camera_.intrinsics;
  const sim::StringPose pose = motion.PoseAt(t_s);
  s->center = camera_.cam_from_world * sim::BeadInWorld(pose, string_, bead);
  if (!(s->center.z() > bead_radius_m_)) return false;  // Behind or around the camera.
  const double r = std::hypot(s->center.x(), s->center.y()) / s->center.z();
  if (!(r <= camera_.max_valid_radius)) return false;
  if (!k.Project(s->center, &s->uv)) return false;
  const double focal = 0.5 * (k.fx + k.fy);
  s->reach_px = 1.5 * focal * bead_radius_m_ / s->center.z() + options_.edge_width_px + 2.0;
  return true;
}

std::vector<Eigen::Vector3d> CameraRenderer::PixelRays(const BeadSample& ref, int x0, int y0,
                                                       int bw, int bh) const {
  const CameraIntrinsics& k = camera_.intrinsics;
  const int x1 = x0 + bw - 1, y1 = y0 + bh - 1;
  // The unit ray of every pixel of the box: invert K, then the distortion by Newton, started
  // from the linearisation at the first sample's centre.
  const Eigen::Vector2d ref_xy(ref.center.x() / ref.center.z(), ref.center.y() / ref.center.z());
  double ref_xd, ref_yd;
  Eigen::Matrix2d ref_j;
  DistortWithJacobian(k.dist, ref_xy.x(), ref_xy.y(), &ref_xd, &ref_yd, &ref_j);
  const Eigen::Matrix2d ref_j_inv = ref_j.inverse();
  std::vector<Eigen::Vector3d> rays(static_cast<size_t>(bw) * bh);
  for (int y = y0; y <= y1; ++y) {
    const double yd = (y - k.cy) / k.fy;
    for (int x = x0; x <= x1; ++x) {
      const double xd = (x - k.cx - k.skew * yd) / k.fx;
      Eigen::Vector2d xy = ref_xy + ref_j_inv * Eigen::Vector2d(xd - ref_xd, yd - ref_yd);
      for (int it = 0; it < 3; ++it) {
        double ex, ey;
        Eigen::Matrix2d j;
        DistortWithJacobian(k.dist, xy.x(), xy.y(), &ex, &ey, &j);
        xy -= j.inverse() * Eigen::Vector2d(ex - xd, ey - yd);
      }
      rays[static_cast<size_t>(y - y0) * bw + (x - x0)] =
          Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
    }
  }
  return rays;
}

void CameraRenderer::DrawBead(const sim::StringMotion& motion, const std::vector<double>& times,
                              int bead, uint8_t* pixels) const {
  if (!(bead_radius_m_ > 0.0)) return;
  const CameraIntrinsics& k = camera_.intrinsics;
  const double focal = 0.5 * (k.fx + k.fy);
  const int w = camera_.info.width, h = camera_.info.height;
  const double line_delay_s = camera_.line_delay_ns * 1e-9;
  using Sample = BeadSample;
  std::vector<Sample> samples;
  double u_min = 1e300, u_max = -1e300, v_min = 1e300, v_max = -1e300;
  auto add_samples = [&](double shift_s) {
    for (double t : times) {
      Sample s;
      if (!SampleBead(motion, t + shift_s, bead, &s)) continue;
      u_min = std::min(u_min, s.uv.x() - s.reach_px);
      u_max = std::max(u_max, s.uv.x() + s.reach_px);
      v_min = std::min(v_min, s.uv.y() - s.reach_px);
      v_max = std::max(v_max, s.uv.y() + s.reach_px);
      samples.push_back(s);
    }
  };
  add_samples(0.0);
  if (line_delay_s > 0.0 && !samples.empty()) {
    // Rolling: the box of the bead at the times of its rows (the first and the last row of the
    // row-0 box, then of that box), plus a margin.
    for (int pass = 0; pass < 2; ++pass) {
      const double first = std::max(0.0, v_min), last = std::min(h - 1.0, v_max);
      samples.clear();
      u_min = v_min = 1e300;
      u_max = v_max = -1e300;
      add_samples(line_delay_s * first);
      add_samples(line_delay_s * last);
      if (samples.empty()) return;
    }
    u_min -= 2.0;
    v_min -= 2.0;
    u_max += 2.0;
    v_max += 2.0;
  }
  if (samples.empty()) return;
  const int x0 = std::max(0, static_cast<int>(std::floor(u_min)));
  const int x1 = std::min(w - 1, static_cast<int>(std::ceil(u_max)));
  const int y0 = std::max(0, static_cast<int>(std::floor(v_min)));
  const int y1 = std::min(h - 1, static_cast<int>(std::ceil(v_max)));
  if (x0 > x1 || y0 > y1) return;
  const int bw = x1 - x0 + 1, bh = y1 - y0 + 1;
  const std::vector<Eigen::Vector3d> rays = PixelRays(samples[samples.size() / 2], x0, y0, bw, bh);
  // Coverage and shaded coverage averaged over the exposure samples.
  std::vector<float> alpha(rays.size(), 0.0f), shaded(rays.size(), 0.0f);
  const double inv_n = 1.0 / static_cast<double>(times.size());
  const double r = bead_radius_m_;
  // Adds sample `s` to the rows [row_min, row_max] of the box.
  auto accumulate = [&](const Sample& s, int row_min, int row_max) {
    const double c2 = s.center.squaredNorm();
    const int sx0 = std::max(x0, static_cast<int>(std::floor(s.uv.x() - s.reach_px)));
    const int sx1 = std::min(x1, static_cast<int>(std::ceil(s.uv.x() + s.reach_px)));
    const int sy0 = std::max({y0, row_min, static_cast<int>(std::floor(s.uv.y() - s.reach_px))});
    const int sy1 = std::min({y1, row_max, static_cast<int>(std::ceil(s.uv.y() + s.reach_px))});
    for (int y = sy0; y <= sy1; ++y) {
      for (int x = sx0; x <= sx1; ++x) {
        const size_t i = static_cast<size_t>(y - y0) * bw + (x - x0);
        const double along = s.center.dot(rays[i]);
        if (!(along > 0.0)) continue;
        const double dist = std::sqrt(std::max(0.0, c2 - along * along));
        // Signed distance from the silhouette, in pixels at that range.
        const double edge_px = (dist - r) * focal / along;
        const double coverage = std::clamp(0.5 - edge_px / options_.edge_width_px, 0.0, 1.0);
        if (coverage <= 0.0) continue;
        const double rho = std::min(1.0, dist / r);
        const double shade = 1.0 - options_.bead_shading * (1.0 - std::sqrt(1.0 - rho * rho));
        alpha[i] += static_cast<float>(coverage * inv_n);
        shaded[i] += static_cast<float>(coverage * shade * inv_n);
      }
    }
  };
  if (line_delay_s > 0.0) {
    // Each row at its own time: the blur samples of row y are shifted by y line delays.
    for (int y = y0; y <= y1; ++y) {
      for (double t : times) {
        Sample s;
        if (SampleBead(motion, t + line_delay_s * y, bead, &s)) accumulate(s, y, y);
      }
    }
  } else {
    for (const Sample& s : samples) accumulate(s, y0, y1);
  }
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const size_t i = static_cast<size_t>(y - y0) * bw + (x - x0);
      if (alpha[i] <= 0.0f) continue;
      const double visible = occluders_.empty() ? 1.0 : 1.0 - OccluderCoverage(x);
      const double a = alpha[i] * visible;
      const double light = options_.bead_level * shaded[i] * visible;
      uint8_t* px = pixels + (static_cast<size_t>(y) * w + x) * channels_;
      switch (layout_) {
        case Layout::kGrey:
          px[0] = ToByte(px[0] * (1.0 - a) + light);
          break;
        case Layout::kRgb:
          for (int c = 0; c < 3; ++c) {
            px[c] = ToByte(px[c] * (1.0 - a) + light * options_.bead_color[c]);
          }
          break;
        case Layout::kBgr:
          for (int c = 0; c < 3; ++c) {
            px[2 - c] = ToByte(px[2 - c] * (1.0 - a) + light * options_.bead_color[c]);
          }
          break;
        case Layout::kBayerRggb:
          px[0] = ToByte(px[0] * (1.0 - a) + light * options_.bead_color[BayerChannel(x, y)]);
          break;
      }
    }
  }
}

void CameraRenderer::AddNoise(uint8_t* pixels, uint64_t noise_index) const {
  if (options_.read_noise_dn <= 0.0 && options_.shot_noise_gain <= 0.0) return;
  const std::vector<int16_t>& table = NoiseTable();
  const size_t mask = table.size() - 1;
  std::mt19937_64 rng =
      sim::MakeRng(options_.seed, sim::RandomStream::kRender,
                   (static_cast<uint64_t>(camera_index_ + 1) << 40) ^ sim::MixSeed(noise_index));
  size_t offset = static_cast<size_t>(rng()) & mask;
  const size_t n = background_.size();
  const int16_t* noise = table.data();
  size_t i = 0;
  while (i < n) {
    // Contiguous runs of the table (no wrap inside the inner loop).
    const size_t run = std::min(n - i, table.size() - offset);
    const int16_t* q = noise + offset;
    uint8_t* p = pixels + i;
    for (size_t j = 0; j < run; ++j) {
      const int32_t v = p[j];
      const int32_t delta = (static_cast<int32_t>(q[j]) * sigma_fixed_[v] + (1 << 19)) >> 20;
      p[j] = static_cast<uint8_t>(std::clamp(v + delta, 0, 255));
    }
    i += run;
    offset = 0;
  }
}

Frame CameraRenderer::ToFrame(std::vector<uint8_t> working) const {
  const int w = camera_.info.width, h = camera_.info.height;
  switch (options_.pixel_format) {
    case PixelFormat::kMono8:
    case PixelFormat::kRgb8:
    case PixelFormat::kBgr8:
    case PixelFormat::kBayerRggb8:
      return Frame::FromPixels(std::move(working), w, h, options_.pixel_format);
    case PixelFormat::kMono16: {
      std::vector<uint8_t> out(static_cast<size_t>(w) * h * 2);
      for (size_t i = 0; i < working.size(); ++i) {
        out[2 * i] = working[i];  // v * 257, little endian.
        out[2 * i + 1] = working[i];
      }
      return Frame::FromPixels(std::move(out), w, h, PixelFormat::kMono16);
    }
    case PixelFormat::kYuyv: {
      std::vector<uint8_t> out(static_cast<size_t>(w) * h * 2);
      // BT.601 full range in 16-bit fixed point; U and V from the mean of the pixel pair.
      auto clamp8 = [](int32_t v) { return static_cast<uint8_t>(std::clamp(v, 0, 255)); };
      const size_t pixels = static_cast<size_t>(w) * h;
      for (size_t p = 0; p + 1 < pixels; p += 2) {
        const uint8_t* a = &working[3 * p];
        const uint8_t* b = a + 3;
        const int32_t ya = (19595 * a[0] + 38470 * a[1] + 7471 * a[2] + 32768) >> 16;
        const int32_t yb = (19595 * b[0] + 38470 * b[1] + 7471 * b[2] + 32768) >> 16;
        const int32_t r = a[0] + b[0], g = a[1] + b[1], bl = a[2] + b[2];  // Twice the mean.
        const int32_t u = ((-11059 * r - 21709 * g + 32768 * bl + 65536) >> 17) + 128;
        const int32_t v = ((32768 * r - 27439 * g - 5329 * bl + 65536) >> 17) + 128;
        out[2 * p] = clamp8(ya);
        out[2 * p + 1] = clamp8(u);
        out[2 * p + 2] = clamp8(yb);
        out[2 * p + 3] = clamp8(v);
      }
      return Frame::FromPixels(std::move(out), w, h, PixelFormat::kYuyv);
    }
  }
  return Frame::FromPixels(std::move(working), w, h, options_.pixel_format);
}

RenderedFrame CameraRenderer::Render(const sim::StringMotion& motion, double t_s,
                                     double exposure_us, uint64_t noise_index) const {
  const int n = options_.motion_blur ? options_.blur_samples : 1;
  const double exposure_s = std::max(0.0, exposure_us) * 1e-6;
  std::vector<double> times;
  times.reserve(n);
  for (int j = 0; j < n; ++j) {
    times.push_back(n == 1 ? t_s : t_s - 0.5 * exposure_s + (j + 0.5) * exposure_s / n);
  }
  RenderedFrame out;
  out.pose = motion.PoseAt(t_s);
  out.beads = ProjectRolling(motion, t_s, out.pose);
  std::vector<uint8_t> working = background_;
  // Far beads first, so that nearer ones paint over them.
  std::vector<int> order(string_.NumBeads());
  for (int b = 0; b < string_.NumBeads(); ++b) order[b] = b;
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return out.beads[a].depth_m > out.beads[b].depth_m; });
  for (int b : order) DrawBead(motion, times, b, working.data());
  AddNoise(working.data(), noise_index);
  out.frame = ToFrame(std::move(working));
  out.frame.camera_id = camera_.info.id;
  return out;
}

}  // namespace plumb::synthetic
