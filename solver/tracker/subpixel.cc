// SPDX-License-Identifier: Apache-2.0
// Centroid and Gaussian-fit localisation of beads, with their uncertainty.
#include "solver/tracker/subpixel.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <vector>

namespace plumb::tracker {
namespace {

struct Sample {
  float x;
  float y;
  float v;
};

// Scratch per thread, so that localising a bead allocates nothing once warm.
struct Scratch {
  std::vector<Sample> inner;
  std::vector<float> ring;
  std::vector<float> xs, ys, ws;
};
Scratch& ThreadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

// Background (median) and noise (1.4826 MAD) of the ring values; false when the ring is empty.
bool RingStats(std::vector<float>* ring, double min_noise, double* level, double* noise,
               double* spread) {
  if (ring->size() < 4) return false;
  const size_t n = ring->size();
  std::nth_element(ring->begin(), ring->begin() + n / 10, ring->end());
  const float p10 = (*ring)[n / 10];
  const size_t mid = n / 2;
  std::nth_element(ring->begin(), ring->begin() + mid, ring->end());
  const float median = (*ring)[mid];
  for (float& v : *ring) v = std::fabs(v - median);
  std::nth_element(ring->begin(), ring->begin() + mid, ring->end());
  *level = median;
  *noise = std::max(1.4826 * (*ring)[mid], min_noise);
  // Twice the dark half-spread (median - 10th percentile): light from the bead itself (motion
  // blur, a neighbour) only raises the upper half, an edge in front of the bead lowers it.
  *spread = 2.0 * (median - p10);
  return true;
}

// Collects the pixels of the disk of radius `r_in` around `c` into `inner` and the ring
// r_in < d <= r_out into `ring` (when not null).
void Gather(const Plane& plane, const Eigen::Vector2d& c, double r_in, double r_out,
            std::vector<Sample>* inner, std::vector<float>* ring) {
  inner->clear();
  if (ring) ring->clear();
  const int y0 = std::max(0, static_cast<int>(std::floor(c.y() - r_out)));
  const int y1 = std::min(plane.height - 1, static_cast<int>(std::ceil(c.y() + r_out)));
  const double r_in2 = r_in * r_in;
  const double r_out2 = r_out * r_out;
  const bool wide = plane.bytes_per_sample == 2;
  for (int y = y0; y <= y1; ++y) {
    const double dy = y - c.y();
    const double half2 = r_out2 - dy * dy;
    if (half2 < 0) continue;
    const double half = std::sqrt(half2);
    // Only the columns of this row inside the outer circle.
    const int x0 = std::max(0, static_cast<int>(std::ceil(c.x() - half)));
    const int x1 = std::min(plane.width - 1, static_cast<int>(std::floor(c.x() + half)));
    const uint8_t* row = plane.Row(y);
    const uint16_t* row16 = reinterpret_cast<const uint16_t*>(row);
    for (int x = x0; x <= x1; ++x) {
      const double dx = x - c.x();
      const float v = wide ? static_cast<float>(row16[x]) : static_cast<float>(row[x]);
      if (dx * dx + dy * dy <= r_in2) {
        inner->push_back(Sample{static_cast<float>(x), static_cast<float>(y), v});
      } else if (ring) {
        ring->push_back(v);
      }
    }
  }
}

float Quality(double amplitude, double noise, double roundness) {
  const double snr = amplitude / std::max(noise, 1e-9);
  return static_cast<float>(std::clamp(roundness, 0.0, 1.0) * (1.0 - std::exp(-snr / 10.0)));
}

bool Centroid(const Plane& plane, const Blob& blob, const LocalizerOptions& o, double r_in,
              double r_out, BeadCandidate* out) {
  Scratch& s = ThreadScratch();
  Eigen::Vector2d c = blob.centroid;
  // One read of the pixels (with a pixel of slack for the re-centring), then everything from
  // the stored samples.
  Gather(plane, c, r_out + 1.0, r_out + 1.0, &s.inner, nullptr);
  const double r_in2 = r_in * r_in;
  const double r_out2 = r_out * r_out;
  s.ring.clear();
  for (const Sample& p : s.inner) {
    const double d2 = (p.x - c.x()) * (p.x - c.x()) + (p.y - c.y()) * (p.y - c.y());
    if (d2 > r_in2 && d2 <= r_out2) s.ring.push_back(p.v);
  }
  double bg, noise, spread;
  if (!RingStats(&s.ring, o.min_noise, &bg, &noise, &spread)) return false;
  // Structure of arrays, background removed and clipped once: the loops below vectorise.
  const int n = static_cast<int>(s.inner.size());
  s.xs.resize(n);
  s.ys.resize(n);
  s.ws.resize(n);
  for (int i = 0; i < n; ++i) {
    s.xs[i] = s.inner[i].x;
    s.ys[i] = s.inner[i].y;
    s.ws[i] = std::max(s.inner[i].v - static_cast<float>(bg), 0.0f);
  }
  const float* xs = s.xs.data();
  const float* ys = s.ys.data();
  const float* ws = s.ws.data();
  const float r_in2f = static_cast<float>(r_in2);
  double w_sum = 0;
  float peak = 0;
  for (int i = 0; i < n; ++i) peak = std::max(peak, ws[i]);
  for (int it = 0; it < std::max(1, o.centroid_iterations); ++it) {
    // Sums relative to the current centre keep float precise (|dx| < 15 px).
    const float cx = static_cast<float>(c.x()), cy = static_cast<float>(c.y());
    float sw = 0, sx = 0, sy = 0;
    for (int i = 0; i < n; ++i) {
      const float dx = xs[i] - cx, dy = ys[i] - cy;
      const float w = (dx * dx + dy * dy <= r_in2f) ? ws[i] : 0.0f;
      sw += w;
      sx += w * dx;
      sy += w * dy;
    }
    if (!(sw > 0)) return false;
    const Eigen::Vector2d step(sx / sw, sy / sw);
    c += step;
    w_sum = sw;
    // The window's pull on the estimate is a small fraction of its offset: 0.01 px is plenty.
    if (step.norm() < 0.01) break;
  }
  // Var(x) = noise^2 sum (x_i - x)^2 / W^2 over the weighted pixels.
  double sxx = 0, syy = 0;
  {
    const float cx = static_cast<float>(c.x()), cy = static_cast<float>(c.y());
    float fxx = 0, fyy = 0;
    for (int i = 0; i < n; ++i) {
      const float dx = xs[i] - cx, dy = ys[i] - cy;
      const float on = (ws[i] > 0 && dx * dx + dy * dy <= r_in2f) ? 1.0f : 0.0f;
      fxx += on * dx * dx;
      fyy += on * dy * dy;
    }
    sxx = fxx;
    syy = fyy;
  }
  out->uv = c;
  out->sigma_px = noise * std::sqrt(0.5 * (sxx + syy)) / w_sum;
  out->amplitude = peak;
  out->background = bg;
  out->noise = noise;
  out->ring_spread = spread;
  return std::isfinite(c.x()) && std::isfinite(c.y());
}

bool GaussianFit(const Plane& plane, const Blob& blob, const LocalizerOptions& o, double r_in,
                 double r_out, BeadCandidate* out) {
  // Start from the centroid (and its background / noise).
  BeadCandidate start;
  if (!Centroid(plane, blob, o, r_in, r_out, &start)) return false;
  Scratch& s = ThreadScratch();
  // Fit over the window and its ring, so the background is constrained.
  Gather(plane, start.uv, r_out, r_out, &s.inner, nullptr);
  const int n = static_cast<int>(s.inner.size());
  if (n < 8) return false;
  using Vec5 = Eigen::Matrix<double, 5, 1>;
  using Mat5 = Eigen::Matrix<double, 5, 5>;
  // p = amplitude, x0, y0, sigma, background.
  double sigma0 = std::max(0.6, 0.5 * std::max(blob.bbox.Width(), blob.bbox.Height()) / 1.5);
  Vec5 p(std::max(start.amplitude, 1.0), start.uv.x(), start.uv.y(), sigma0, start.background);
  auto evaluate = [&](const Vec5& q, Mat5* h, Vec5* g) {
    double cost = 0;
    if (h) h->setZero();
    if (g) g->setZero();
    const double inv_s2 = 1.0 / (q[3] * q[3]);
    for (const Sample& smp : s.inner) {
      const double dx = smp.x - q[1];
      const double dy = smp.y - q[2];
      const double d2 = dx * dx + dy * dy;
      const double e = std::exp(-0.5 * d2 * inv_s2);
      const double r = smp.v - (q[4] + q[0] * e);
      cost += r * r;
      if (h) {
        Vec5 j;
        j << e, q[0] * e * dx * inv_s2, q[0] * e * dy * inv_s2, q[0] * e * d2 * inv_s2 / q[3], 1.0;
        h->selfadjointView<Eigen::Lower>().rankUpdate(j);
        *g += j * r;
      }
    }
    if (h) *h = h->selfadjointView<Eigen::Lower>();
    return cost;
  };
  Mat5 h;
  Vec5 g;
  double cost = evaluate(p, &h, &g);
  double lambda = 1e-3;
  bool converged = false;
  for (int it = 0; it < o.max_iterations; ++it) {
    Mat5 a = h;
    a.diagonal() *= 1.0 + lambda;
    const Vec5 step = a.ldlt().solve(g);
    Vec5 q = p + step;
    if (!(q[3] > 0.2) || !(q[0] > 0) || !step.allFinite()) {
      lambda *= 10;
      continue;
    }
    Mat5 hq;
    Vec5 gq;
    const double cq = evaluate(q, &hq, &gq);
    if (cq < cost) {
      p = q;
      h = hq;
      g = gq;
      cost = cq;
      lambda = std::max(lambda * 0.3, 1e-7);
      if (std::hypot(step[1], step[2]) < o.convergence_px) {
        converged = true;
        break;
      }
    } else {
      lambda *= 10;
      if (lambda > 1e8) break;
    }
  }
  (void)converged;  // A fit that stalls at its best cost is still usable.
  // The centre must stay near the blob: a runaway fit is a failure.
  if ((Eigen::Vector2d(p[1], p[2]) - start.uv).norm() > 0.5 * r_in + 0.5) return false;
  // The covariance from the noise measured in the ring: the residual variance would also count
  // the (symmetric, centre-neutral) mismatch between a Gaussian and the real bead profile.
  const double dof = std::max(1, n - 5);
  const double residual_var = cost / dof;
  const Mat5 cov = h.ldlt().solve(Mat5::Identity()) * (start.noise * start.noise);
  if (!cov.allFinite()) return false;
  out->uv = Eigen::Vector2d(p[1], p[2]);
  out->sigma_px = std::sqrt(std::max(0.0, 0.5 * (cov(1, 1) + cov(2, 2))));
  out->amplitude = p[0];
  out->background = p[4];
  out->noise = std::max(std::sqrt(residual_var), o.min_noise);
  out->ring_spread = start.ring_spread;
  return out->uv.allFinite();
}

}  // namespace

const char* LocalizationMethodName(LocalizationMethod method) {
  return method == LocalizationMethod::kCentroid ? "centroid" : "gaussian";
}

StatusOr<LocalizationMethod> ParseLocalizationMethod(const std::string& name) {
  std::string n;
  for (char c : name) n += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "centroid") return LocalizationMethod::kCentroid;
  if (n == "gaussian" || n == "gaussian_fit" || n == "gauss") {
    return LocalizationMethod::kGaussianFit;
  }
  return InvalidArgument("unknown localization method '" + name +
                         "' (expected centroid or gaussian)");
}

Status LocalizerOptions::Check() const {
  if (!(window_margin_px >= 0.0 && window_margin_px <= 50.0)) {
    return InvalidArgument("tracker window_margin_px must be in [0, 50]");
  }
  if (!(ring_width_px >= 1.0 && ring_width_px <= 50.0)) {
    return InvalidArgument("tracker ring_width_px must be in [1, 50]");
  }
  if (centroid_iterations < 1) return InvalidArgument("tracker centroid_iterations must be >= 1");
  if (max_iterations < 1) return InvalidArgument("tracker max_iterations must be >= 1");
  if (!(convergence_px > 0.0)) return InvalidArgument("tracker convergence_px must be > 0");
  if (!(min_noise > 0.0)) return InvalidArgument("tracker min_noise must be > 0");
  if (!(frame_noise >= 0.0)) return InvalidArgument("tracker frame_noise must be >= 0");
  if (!(ring_spread_sigmas > 0.0)) return InvalidArgument("tracker ring_spread_sigmas must be > 0");
  if (!(ring_spread_contrast >= 0.0)) {
    return InvalidArgument("tracker ring_spread_contrast must be >= 0");
  }
  return Status::Ok();
}

bool LocalizeBlob(const Plane& plane, const Blob& blob, const LocalizerOptions& options,
                  BeadCandidate* candidate) {
  const double r_eq = std::sqrt(std::max(blob.area, 1) / M_PI);
  const double r_in = r_eq + options.window_margin_px;
  const double r_out = r_in + options.ring_width_px;
  BeadCandidate c;
  const bool ok = options.method == LocalizationMethod::kCentroid
                      ? Centroid(plane, blob, options, r_in, r_out, &c)
                      : GaussianFit(plane, blob, options, r_in, r_out, &c);
  if (!ok) return false;
  if (options.frame_noise > 0 &&
      c.ring_spread > std::max(options.ring_spread_sigmas * options.frame_noise,
                               options.ring_spread_contrast * c.amplitude)) {
    return false;  // Cut by an edge: its centre would be biased.
  }
  c.radius_px = r_eq;
  c.roundness = blob.roundness;
  c.area = blob.area;
  c.quality = Quality(c.amplitude, c.noise, blob.roundness);
  *candidate = c;
  return true;
}

}  // namespace plumb::tracker
