// SPDX-License-Identifier: Apache-2.0
// Centroid and Gaussian-fit localisation of beads, with their uncertainty.
#include "solver/tracker/subpixel.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <vector>

#include "solver/io/text_file.h"
#include "solver/math/constants.h"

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
  std::vector<Sample> ring_xy;  // The ring's pixels, x and y relative to the window's c0.
  std::vector<int64_t> prefix;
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

// Background (median), noise (1.4826 MAD) and dark spread of 8-bit ring values from their
// histogram: the same order statistics as RingStats, without sorting.
bool RingStatsHistogram(const uint16_t* hist, int n, double min_noise, double* level, double* noise,
                        double* spread) {
  if (n < 4) return false;
  // The value of rank k (0-based) in sorted order.
  auto rank = [&](int k) {
    int acc = 0;
    for (int v = 0; v < 256; ++v) {
      acc += hist[v];
      if (acc > k) return v;
    }
    return 255;
  };
  const int p10 = rank(n / 10);
  const int median = rank(n / 2);
  // Rank n/2 of |v - median|: deviations d = 0, 1, ... take hist[median -+ d].
  int acc = hist[median];
  int mad = 0;
  while (acc <= n / 2 && mad < 255) {
    ++mad;
    if (median - mad >= 0) acc += hist[median - mad];
    if (median + mad <= 255) acc += hist[median + mad];
  }
  *level = median;
  *noise = std::max(1.4826 * mad, min_noise);
  *spread = 2.0 * (median - p10);
  return true;
}

// Columns [*x0, *x1] of a row at height dy from a centre at column cx within radius r (empty
// when *x0 > *x1), clipped to [0, w - 1].
inline void RowSpan(double cx, double dy, double r2, int w, int* x0, int* x1) {
  const double half2 = r2 - dy * dy;
  if (half2 < 0) {
    *x0 = 1;
    *x1 = 0;
    return;
  }
  const double half = std::sqrt(half2);
  *x0 = std::max(0, static_cast<int>(std::ceil(cx - half)));
  *x1 = std::min(w - 1, static_cast<int>(std::floor(cx + half)));
}

// The box of pixels a centroid reads: the blob's centroid c0 +- reach (r_out + a pixel of slack
// for the re-centring), clipped to the plane. Window columns and rows count from (x0, y0).
struct CentroidWindow {
  Eigen::Vector2d c0{0, 0};
  int x0 = 0;
  int y0 = 0;
  int width = 0;
  int height = 0;
  bool wide = false;  // 16-bit samples.
  double r_in2 = 0;
  double r_out2 = 0;
  double reach2 = 0;
  double cx0 = 0;  // c0.x() in window columns.

  // Window row j from its first column.
  const uint8_t* Row(const Plane& plane, int j) const {
    return plane.Row(y0 + j) + static_cast<std::ptrdiff_t>(x0) * plane.bytes_per_sample;
  }
};

// The window of `c0` with radii r_in < r_out; false when it misses the plane.
bool MakeCentroidWindow(const Plane& plane, const Eigen::Vector2d& c0, double r_in, double r_out,
                        CentroidWindow* win) {
  const double reach = r_out + 1.0;  // A pixel of slack for the re-centring.
  const int bx0 = std::max(0, static_cast<int>(std::ceil(c0.x() - reach)));
  const int bx1 = std::min(plane.width - 1, static_cast<int>(std::floor(c0.x() + reach)));
  const int by0 = std::max(0, static_cast<int>(std::ceil(c0.y() - reach)));
  const int by1 = std::min(plane.height - 1, static_cast<int>(std::floor(c0.y() + reach)));
  if (bx0 > bx1 || by0 > by1) return false;
  win->c0 = c0;
  win->x0 = bx0;
  win->y0 = by0;
  win->width = bx1 - bx0 + 1;
  win->height = by1 - by0 + 1;
  win->wide = plane.bytes_per_sample == 2;
  win->r_in2 = r_in * r_in;
  win->r_out2 = r_out * r_out;
  win->reach2 = reach * reach;
  win->cx0 = c0.x() - bx0;
  return true;
}

// The local background of a bead and the brightest sample near it. The background is a plane,
// background + slope . (x - c0): the renderer's and a real room's backgrounds (texture,
// vignetting, a lamp's falloff) are sloped around a bead, and a constant level leaves the slope
// in the weights of the pixels beside the bead, which pulls the centroid towards the brighter
// side by a fraction of a hundredth of a pixel that does not average out over frames for a bead
// that moves little.
struct RingLevels {
  double background = 0;  // The plane's level at c0 (the ring's median when it is flat).
  Eigen::Vector2d slope{0, 0};
  double noise = 0;
  double spread = 0;
  int peak = 0;
};

// The least-squares plane v = a + g . (x, y) through the ring's pixels within 3 noise of its
// median (the light of a neighbour or of the bead's own blur left out); keeps the median level
// and no slope with fewer than 12 such pixels or a degenerate ring.
void FitRingPlane(const std::vector<Sample>& ring, RingLevels* levels) {
  // The normal equations' sums, in floats of the samples' own size (a ring has ~100 pixels).
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0, sv = 0, sxv = 0, syv = 0;
  const float lo = static_cast<float>(levels->background - 3.0 * levels->noise);
  const float hi = static_cast<float>(levels->background + 3.0 * levels->noise);
  for (const Sample& p : ring) {
    if (p.v < lo || p.v > hi) continue;
    n += 1;
    sx += p.x;
    sy += p.y;
    sxx += p.x * p.x;
    sxy += p.x * p.y;
    syy += p.y * p.y;
    sv += p.v;
    sxv += p.x * p.v;
    syv += p.y * p.v;
  }
  if (n < 12) return;
  Eigen::Matrix3d ata;
  ata << n, sx, sy, sx, sxx, sxy, sy, sxy, syy;
  const Eigen::Vector3d atb(sv, sxv, syv);
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-9)) return;
  const Eigen::Vector3d plane = ldlt.solve(atb);
  if (!plane.allFinite()) return;
  levels->background = plane[0];
  levels->slope = plane.tail<2>();
}

// Centroid pass 1: the ring r_in < d <= r_out around the blob's centroid (its order statistics:
// RingStats, or RingStatsHistogram for 8-bit samples) and the peak inside the reach. False when
// the ring is too small.
bool MeasureRing(const Plane& plane, const CentroidWindow& win, double min_noise,
                 std::vector<float>* ring, std::vector<Sample>* ring_xy, RingLevels* levels) {
  uint16_t hist[256];
  int ring_n = 0;
  if (!win.wide) std::fill(hist, hist + 256, uint16_t{0});
  ring->clear();
  ring_xy->clear();
  int peak_raw = 0;
  for (int j = 0; j < win.height; ++j) {
    const int y = win.y0 + j;
    const double dy = y - win.c0.y();
    int o0, o1, n0, n1, a0, a1;
    RowSpan(win.cx0, dy, win.reach2, win.width, &a0, &a1);
    RowSpan(win.cx0, dy, win.r_out2, win.width, &o0, &o1);
    RowSpan(win.cx0, dy, win.r_in2, win.width, &n0, &n1);
    if (n0 > n1) {  // The row misses the inner disk: all of [o0, o1] is ring.
      n0 = o1 + 1;
      n1 = o1;
    }
    const uint8_t* row = win.Row(plane, j);
    const uint16_t* r16 = reinterpret_cast<const uint16_t*>(row);
    const auto value = [&](int i) { return win.wide ? r16[i] : row[i]; };
    const auto add_ring = [&](int i) {
      ring_xy->push_back(Sample{static_cast<float>(i - win.cx0), static_cast<float>(dy),
                                static_cast<float>(value(i))});
    };
    if (win.wide) {
      for (int i = a0; i <= a1; ++i) peak_raw = std::max<int>(peak_raw, r16[i]);
      for (int i = o0; i < n0; ++i) ring->push_back(r16[i]);
      for (int i = n1 + 1; i <= o1; ++i) ring->push_back(r16[i]);
    } else {
      for (int i = a0; i <= a1; ++i) peak_raw = std::max<int>(peak_raw, row[i]);
      for (int i = o0; i < n0; ++i) ++hist[row[i]];
      for (int i = n1 + 1; i <= o1; ++i) ++hist[row[i]];
      ring_n += std::max(0, n0 - o0) + std::max(0, o1 - n1);
    }
    for (int i = o0; i < n0; ++i) add_ring(i);
    for (int i = n1 + 1; i <= o1; ++i) add_ring(i);
  }
  levels->peak = peak_raw;
  const bool ok =
      win.wide ? RingStats(ring, min_noise, &levels->background, &levels->noise, &levels->spread)
               : RingStatsHistogram(hist, ring_n, min_noise, &levels->background, &levels->noise,
                                    &levels->spread);
  if (ok) FitRingPlane(*ring_xy, levels);
  return ok;
}

// Per-row prefix sums over the window's columns i of the weights w and of w i: window row j's
// sums over columns [i0, i1] are W(j, i1 + 1) - W(j, i0) (likewise WI).
//
// A bead is an object in front of the background: a pixel that it covers by a fraction a reads
// v = (1 - a) B + a F, B the background there (the ring's plane) and F the bead's level, so
// that a = (v - B) / (F - B). The weights are these coverages (times the contrast at the
// centre, F - B(c0), to keep the units of v): the centroid of the bead's silhouette, whatever
// the background does under it. The plain v - B leaves (F - B) in the weights, heavier on the
// darker side of a sloped background by g r / (F - B): a bias of about g r^2 / (4 (F - B)),
// 0.005 px for a slope g of 0.2 grey levels per pixel across a bead of radius 4 px and contrast
// 150, the size of a texture's slope and fixed where the texture is, so it did not average out
// over frames (the rendered 5-camera room's intrinsics at 3-4 times their reported sd). F is the
// peak sample; an error in it changes the slope's correction only, a second-order effect. The
// denominator is kept above a quarter of the centre's contrast (a background as bright as the
// bead makes its coverage unmeasurable there).
class WeightPrefixSums {
 public:
  // The weights in fixed point, 1/kScale of a sample unit (a rounding far below the noise), so
  // that the running sums stay integer additions.
  static constexpr double kScale = 16.0;

  // Centroid pass 2.
  void Build(const Plane& plane, const CentroidWindow& win, const RingLevels& ring,
             std::vector<int64_t>* storage) {
    stride_ = win.width + 1;
    storage->resize(static_cast<size_t>(2) * stride_ * win.height);
    data_ = storage->data();
    const double cy0 = win.c0.y() - win.y0;
    // The bead's level and its contrast over the background at the centre, scaled.
    const double peak = kScale * ring.peak;
    const double contrast = peak - kScale * ring.background;
    for (int j = 0; j < win.height; ++j) {
      int64_t* p0 = W(j);
      int64_t* p1 = WI(j);
      const uint8_t* row = win.Row(plane, j);
      const uint16_t* r16 = reinterpret_cast<const uint16_t*>(row);
      // The background along the row, scaled: level + slope . (i - cx0, j - cy0).
      const double b0 =
          kScale * (ring.background - ring.slope.x() * win.cx0 + ring.slope.y() * (j - cy0));
      const double bi = kScale * ring.slope.x();
      int64_t a = 0, b = 0;
      p0[0] = p1[0] = 0;
      for (int i = 0; i < win.width; ++i) {
        const double v = kScale * (win.wide ? r16[i] : row[i]);
        const double bg = b0 + bi * i;
        double w_pixel = std::max(v - bg, 0.0);
        if (contrast > 0) w_pixel *= contrast / std::max(peak - bg, 0.25 * contrast);
        const int64_t w = static_cast<int64_t>(w_pixel + 0.5);
        a += w;
        b += w * i;
        p0[i + 1] = a;
        p1[i + 1] = b;
      }
    }
  }
  int64_t* W(int j) const { return data_ + static_cast<size_t>(2) * stride_ * j; }
  int64_t* WI(int j) const { return W(j) + stride_; }

 private:
  int64_t* data_ = nullptr;
  int stride_ = 0;
};

// Centroid pass 3: the weighted centroid (cx, cy) (window coordinates) over the disk of radius
// r_in around it, re-centred up to `iterations` times, and the total weight of its disk. False
// when the disk holds no weight.
bool Recentre(const WeightPrefixSums& sums, const CentroidWindow& win, double r_in, int iterations,
              double* cx_io, double* cy_io, int64_t* w_sum) {
  double cx = *cx_io, cy = *cy_io;
  for (int it = 0; it < std::max(1, iterations); ++it) {
    // Sums over the disk of radius r_in around (cx, cy), one span per row.
    int64_t sw = 0, swx = 0, swy = 0;
    const int j0 = std::max(0, static_cast<int>(std::ceil(cy - r_in)));
    const int j1 = std::min(win.height - 1, static_cast<int>(std::floor(cy + r_in)));
    for (int j = j0; j <= j1; ++j) {
      int i0, i1;
      RowSpan(cx, j - cy, win.r_in2, win.width, &i0, &i1);
      if (i0 > i1) continue;
      const int64_t* p0 = sums.W(j);
      const int64_t* p1 = sums.WI(j);
      const int64_t w = p0[i1 + 1] - p0[i0];
      sw += w;
      swx += p1[i1 + 1] - p1[i0];
      swy += w * j;
    }
    if (sw <= 0) return false;
    const double nx = static_cast<double>(swx) / static_cast<double>(sw);
    const double ny = static_cast<double>(swy) / static_cast<double>(sw);
    const double step2 = (nx - cx) * (nx - cx) + (ny - cy) * (ny - cy);
    cx = nx;
    cy = ny;
    *w_sum = sw;
    // The window's pull on the estimate is a small fraction of its offset: 0.01 px is plenty.
    if (step2 < 1e-4) break;
  }
  *cx_io = cx;
  *cy_io = cy;
  return true;
}

// Centroid pass 4: sqrt((sxx + syy) / 2), where sxx and syy sum (x_i - cx)^2 and (y_i - cy)^2
// over the weighted pixels of the disk of radius r_in around (cx, cy). As Var(x) = noise^2 sxx /
// W^2 (likewise y), noise times this over W is the RMS of the two coordinates' deviations.
double WeightedPixelSpread(const WeightPrefixSums& sums, const CentroidWindow& win, double r_in,
                           double cx, double cy) {
  double sxx = 0, syy = 0;
  const int j0 = std::max(0, static_cast<int>(std::ceil(cy - r_in)));
  const int j1 = std::min(win.height - 1, static_cast<int>(std::floor(cy + r_in)));
  for (int j = j0; j <= j1; ++j) {
    int i0, i1;
    RowSpan(cx, j - cy, win.r_in2, win.width, &i0, &i1);
    const int64_t* p0 = sums.W(j);
    const double dy = j - cy;
    for (int i = i0; i <= i1; ++i) {
      if (p0[i + 1] == p0[i]) continue;  // w = 0.
      const double dx = i - cx;
      sxx += dx * dx;
      syy += dy * dy;
    }
  }
  return std::sqrt(0.5 * (sxx + syy));
}

// Background-removed, intensity-weighted centroid over the disk of radius r_in, re-centred up to
// centroid_iterations times; the background and noise come from the ring r_in < d <= r_out
// around the blob's centroid. The window's pixels are read once into per-row prefix sums of the
// (integer) weights, so that each re-centring costs one step per row, not per pixel.
bool Centroid(const Plane& plane, const Blob& blob, const LocalizerOptions& o, double r_in,
              double r_out, BeadCandidate* out) {
  Scratch& s = ThreadScratch();
  CentroidWindow win;
  if (!MakeCentroidWindow(plane, blob.centroid, r_in, r_out, &win)) return false;
  RingLevels ring;
  if (!MeasureRing(plane, win, o.min_noise, &s.ring, &s.ring_xy, &ring)) return false;
  WeightPrefixSums sums;
  sums.Build(plane, win, ring, &s.prefix);
  double cx = win.cx0, cy = win.c0.y() - win.y0;
  int64_t w_sum = 0;
  if (!Recentre(sums, win, r_in, o.centroid_iterations, &cx, &cy, &w_sum)) return false;
  const double sigma_sum = WeightedPixelSpread(sums, win, r_in, cx, cy);
  out->uv = Eigen::Vector2d(cx + win.x0, cy + win.y0);
  out->sigma_px = ring.noise * sigma_sum / (static_cast<double>(w_sum) / WeightPrefixSums::kScale);
  out->amplitude = std::max(ring.peak - ring.background, 0.0);
  out->background = ring.background;
  out->noise = ring.noise;
  out->ring_spread = ring.spread;
  return std::isfinite(out->uv.x()) && std::isfinite(out->uv.y());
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
  const std::string n = io::AsciiLower(name);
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
  const double r_eq = std::sqrt(std::max(blob.area, 1) / kPi);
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
