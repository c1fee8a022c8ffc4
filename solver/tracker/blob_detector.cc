// SPDX-License-Identifier: Apache-2.0
// Threshold row scanning (AVX2 / SSE2 / scalar, chosen at run time) and run-length connected
// components for the bead tracker.
#include "solver/tracker/blob_detector.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define PLUMB_TRACKER_X86 1
#endif

namespace plumb::tracker {
namespace {

// A row scanner writes the runs of samples >= thr of `n` samples as (first, last) pairs of
// indices into `runs` (room for n + 2 ints) and returns the number of pairs.
using ScanFn8 = int (*)(const uint8_t* row, int n, int thr, int32_t* runs);
using ScanFn16 = int (*)(const uint16_t* row, int n, int thr, int32_t* runs);

template <typename T>
int ScanScalar(const T* p, int n, int thr, int32_t* runs, int x, int open, int count) {
  for (; x < n; ++x) {
    const bool on = p[x] >= thr;
    if (on && open < 0) {
      open = x;
    } else if (!on && open >= 0) {
      runs[2 * count] = open;
      runs[2 * count + 1] = x - 1;
      ++count;
      open = -1;
    }
  }
  if (open >= 0) {
    runs[2 * count] = open;
    runs[2 * count + 1] = n - 1;
    ++count;
  }
  return count;
}

int Scan8Scalar(const uint8_t* p, int n, int thr, int32_t* runs) {
  return ScanScalar(p, n, thr, runs, 0, -1, 0);
}
int Scan16Scalar(const uint16_t* p, int n, int thr, int32_t* runs) {
  return ScanScalar(p, n, thr, runs, 0, -1, 0);
}

#if PLUMB_TRACKER_X86
// Appends the runs of a `bits`-pixel mask (bit i = pixel base + i, bits <= 64) to `runs`; `open`
// carries a run that is still open at the end of the previous block.
inline void EmitMask(uint64_t mask, int bits, int base, int* open, int32_t* runs, int* count) {
  const uint64_t valid = bits == 64 ? ~0ull : ((1ull << bits) - 1);
  int pos = 0;
  while (pos < bits) {
    if (*open >= 0) {
      const uint64_t zeros = (~mask & valid) >> pos;
      if (zeros == 0) return;
      const int z = pos + __builtin_ctzll(zeros);
      runs[2 * *count] = *open;
      runs[2 * *count + 1] = base + z - 1;
      ++*count;
      *open = -1;
      pos = z;
    } else {
      const uint64_t ones = mask >> pos;
      if (ones == 0) return;
      const int o = pos + __builtin_ctzll(ones);
      *open = base + o;
      pos = o;
    }
  }
}

inline void CloseOpen(int x, int* open, int32_t* runs, int* count) {
  if (*open >= 0) {
    runs[2 * *count] = *open;
    runs[2 * *count + 1] = x - 1;
    ++*count;
    *open = -1;
  }
}

int Scan8Sse2(const uint8_t* p, int n, int thr, int32_t* runs) {
  const __m128i t = _mm_set1_epi8(static_cast<char>(thr - 1));
  const __m128i z = _mm_setzero_si128();
  int open = -1;
  int count = 0;
  int x = 0;
  for (; x + 64 <= n; x += 64) {
    const __m128i a = _mm_subs_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + x)), t);
    const __m128i b =
        _mm_subs_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + x + 16)), t);
    const __m128i c =
        _mm_subs_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + x + 32)), t);
    const __m128i d =
        _mm_subs_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + x + 48)), t);
    const __m128i any = _mm_or_si128(_mm_or_si128(a, b), _mm_or_si128(c, d));
    if (_mm_movemask_epi8(_mm_cmpeq_epi8(any, z)) == 0xFFFF) {
      CloseOpen(x, &open, runs, &count);
      continue;
    }
    const uint64_t ma = static_cast<uint16_t>(~_mm_movemask_epi8(_mm_cmpeq_epi8(a, z)));
    const uint64_t mb = static_cast<uint16_t>(~_mm_movemask_epi8(_mm_cmpeq_epi8(b, z)));
    const uint64_t mc = static_cast<uint16_t>(~_mm_movemask_epi8(_mm_cmpeq_epi8(c, z)));
    const uint64_t md = static_cast<uint16_t>(~_mm_movemask_epi8(_mm_cmpeq_epi8(d, z)));
    EmitMask(ma | (mb << 16) | (mc << 32) | (md << 48), 64, x, &open, runs, &count);
  }
  return ScanScalar(p, n, thr, runs, x, open, count);
}

__attribute__((target("avx2"))) int Scan8Avx2(const uint8_t* p, int n, int thr, int32_t* runs) {
  const __m256i t = _mm256_set1_epi8(static_cast<char>(thr - 1));
  const __m256i z = _mm256_setzero_si256();
  int open = -1;
  int count = 0;
  int x = 0;
  // 128 samples per step while the row is empty; most of a bead frame is.
  for (; x + 128 <= n; x += 128) {
    const __m256i a =
        _mm256_subs_epu8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + x)), t);
    const __m256i b =
        _mm256_subs_epu8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + x + 32)), t);
    const __m256i c =
        _mm256_subs_epu8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + x + 64)), t);
    const __m256i d =
        _mm256_subs_epu8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + x + 96)), t);
    const __m256i any = _mm256_or_si256(_mm256_or_si256(a, b), _mm256_or_si256(c, d));
    if (_mm256_testz_si256(any, any)) {
      CloseOpen(x, &open, runs, &count);
      continue;
    }
    const uint64_t ma = static_cast<uint32_t>(~_mm256_movemask_epi8(_mm256_cmpeq_epi8(a, z)));
    const uint64_t mb = static_cast<uint32_t>(~_mm256_movemask_epi8(_mm256_cmpeq_epi8(b, z)));
    const uint64_t mc = static_cast<uint32_t>(~_mm256_movemask_epi8(_mm256_cmpeq_epi8(c, z)));
    const uint64_t md = static_cast<uint32_t>(~_mm256_movemask_epi8(_mm256_cmpeq_epi8(d, z)));
    EmitMask(ma | (mb << 32), 64, x, &open, runs, &count);
    EmitMask(mc | (md << 32), 64, x + 64, &open, runs, &count);
  }
  for (; x + 32 <= n; x += 32) {
    const __m256i a =
        _mm256_subs_epu8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + x)), t);
    const uint64_t ma = static_cast<uint32_t>(~_mm256_movemask_epi8(_mm256_cmpeq_epi8(a, z)));
    if (ma == 0) {
      CloseOpen(x, &open, runs, &count);
      continue;
    }
    EmitMask(ma, 32, x, &open, runs, &count);
  }
  // The tail (short rows of a search square are mostly tail): one load that ends at the row's
  // end, overlapping what was scanned, its already scanned lanes shifted out.
  if (x < n && n >= 32) {
    const int base = n - 32;  // x - base is in (0, 32).
    const __m256i a =
        _mm256_subs_epu8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + base)), t);
    const uint64_t m = static_cast<uint32_t>(~_mm256_movemask_epi8(_mm256_cmpeq_epi8(a, z)));
    EmitMask(m >> (x - base), n - x, x, &open, runs, &count);
    CloseOpen(n, &open, runs, &count);
    return count;
  }
  if (n >= 16 && n < 32) {  // Nothing scanned yet: two overlapping 16-sample loads.
    const __m128i t16 = _mm256_castsi256_si128(t);
    const __m128i z16 = _mm_setzero_si128();
    const __m128i a = _mm_subs_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)), t16);
    const __m128i b =
        _mm_subs_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + n - 16)), t16);
    const uint64_t ma = static_cast<uint16_t>(~_mm_movemask_epi8(_mm_cmpeq_epi8(a, z16)));
    const uint64_t mb = static_cast<uint16_t>(~_mm_movemask_epi8(_mm_cmpeq_epi8(b, z16)));
    EmitMask(ma | (mb << (n - 16)), n, 0, &open, runs, &count);
    CloseOpen(n, &open, runs, &count);
    return count;
  }
  return ScanScalar(p, n, thr, runs, x, open, count);
}

__attribute__((target("avx2"))) int Scan16Avx2(const uint16_t* p, int n, int thr, int32_t* runs) {
  const __m256i t = _mm256_set1_epi16(static_cast<short>(thr - 1));
  const __m256i z = _mm256_setzero_si256();
  int open = -1;
  int count = 0;
  int x = 0;
  for (; x + 64 <= n; x += 64) {
    const __m256i a =
        _mm256_subs_epu16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + x)), t);
    const __m256i b =
        _mm256_subs_epu16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + x + 16)), t);
    const __m256i c =
        _mm256_subs_epu16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + x + 32)), t);
    const __m256i d =
        _mm256_subs_epu16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + x + 48)), t);
    const __m256i any = _mm256_or_si256(_mm256_or_si256(a, b), _mm256_or_si256(c, d));
    if (_mm256_testz_si256(any, any)) {
      CloseOpen(x, &open, runs, &count);
      continue;
    }
    // 0xFFFF lanes where the sample is below the threshold; packed to bytes in pixel order.
    const __m256i ab = _mm256_permute4x64_epi64(
        _mm256_packs_epi16(_mm256_cmpeq_epi16(a, z), _mm256_cmpeq_epi16(b, z)), 0xD8);
    const __m256i cd = _mm256_permute4x64_epi64(
        _mm256_packs_epi16(_mm256_cmpeq_epi16(c, z), _mm256_cmpeq_epi16(d, z)), 0xD8);
    const uint64_t mab = static_cast<uint32_t>(~_mm256_movemask_epi8(ab));
    const uint64_t mcd = static_cast<uint32_t>(~_mm256_movemask_epi8(cd));
    EmitMask(mab | (mcd << 32), 64, x, &open, runs, &count);
  }
  return ScanScalar(p, n, thr, runs, x, open, count);
}
#endif  // PLUMB_TRACKER_X86

struct Scanner {
  const char* name;
  ScanFn8 scan8;
  ScanFn16 scan16;
};

bool CpuHas(const std::string& name) {
#if PLUMB_TRACKER_X86
  if (name == "avx2") return __builtin_cpu_supports("avx2");
  if (name == "sse2") return __builtin_cpu_supports("sse2");
#endif
  return name == "scalar";
}

Scanner MakeScanner(const std::string& name) {
#if PLUMB_TRACKER_X86
  if (name == "avx2") return Scanner{"avx2", &Scan8Avx2, &Scan16Avx2};
  if (name == "sse2") return Scanner{"sse2", &Scan8Sse2, &Scan16Scalar};
#endif
  return Scanner{"scalar", &Scan8Scalar, &Scan16Scalar};
}

Scanner& ActiveScanner() {
  static Scanner scanner = MakeScanner(CpuHas("avx2") ? "avx2" : CpuHas("sse2") ? "sse2" : "");
  return scanner;
}

// Sum of k^2 for k in [0, n].
inline double SumSquares(double n) { return n * (n + 1.0) * (2.0 * n + 1.0) / 6.0; }

}  // namespace

Rect Rect::Intersect(const Rect& o) const {
  Rect r{std::max(x0, o.x0), std::max(y0, o.y0), std::min(x1, o.x1), std::min(y1, o.y1)};
  if (r.Empty()) return Rect{};
  return r;
}

Status DetectorOptions::Check() const {
  if (threshold < 0) return InvalidArgument("tracker threshold must be >= 0 (0 = automatic)");
  if (!(threshold_sigmas > 0.0) || !std::isfinite(threshold_sigmas)) {
    return InvalidArgument("tracker threshold_sigmas must be > 0");
  }
  if (!(min_contrast > 0.0) || !std::isfinite(min_contrast)) {
    return InvalidArgument("tracker min_contrast must be > 0");
  }
  if (min_area_px < 1) return InvalidArgument("tracker min_area_px must be >= 1");
  if (max_area_px < min_area_px) {
    return InvalidArgument("tracker max_area_px (" + std::to_string(max_area_px) +
                           ") must be >= min_area_px (" + std::to_string(min_area_px) + ")");
  }
  if (!(min_roundness >= 0.0 && min_roundness <= 1.0)) {
    return InvalidArgument("tracker min_roundness must be in [0, 1]");
  }
  if (max_runs < 1) return InvalidArgument("tracker max_runs must be >= 1");
  return Status::Ok();
}

const char* RowScannerName() { return ActiveScanner().name; }

bool SetRowScanner(const std::string& name) {
  if (!CpuHas(name)) return false;
  ActiveScanner() = MakeScanner(name);
  return true;
}

BackgroundStats EstimateBackground(const Plane& plane, int step) {
  step = std::max(step, 1);
  const bool wide = plane.bytes_per_sample == 2;
  // 8-bit: exact histogram; 16-bit: 4096 bins of 16 levels.
  const int shift = wide ? 4 : 0;
  const int bins = (plane.max_value >> shift) + 1;
  std::vector<uint32_t> hist(static_cast<size_t>(bins), 0);
  std::vector<uint32_t> diff(static_cast<size_t>(bins), 0);
  uint64_t total = 0;
  uint64_t diffs = 0;
  for (int y = step / 2; y < plane.height; y += step) {
    const uint8_t* row = plane.Row(y);
    if (wide) {
      const uint16_t* r16 = reinterpret_cast<const uint16_t*>(row);
      for (int x = step / 2; x + 1 < plane.width; x += step) {
        ++hist[r16[x] >> shift];
        ++diff[std::abs(r16[x + 1] - r16[x]) >> shift];
      }
    } else {
      for (int x = step / 2; x + 1 < plane.width; x += step) {
        ++hist[row[x]];
        ++diff[std::abs(row[x + 1] - row[x])];
      }
    }
    const uint64_t n = static_cast<uint64_t>((plane.width - 1 - step / 2 + step - 1) / step);
    total += n;
    diffs += n;
  }
  BackgroundStats stats;
  if (wide) {
    uint16_t peak = 0;
    for (int y = 0; y < plane.height; ++y) {
      const uint16_t* r16 = reinterpret_cast<const uint16_t*>(plane.Row(y));
      for (int x = 0; x < plane.width; ++x) peak = std::max(peak, r16[x]);
    }
    stats.peak = peak;
  }
  if (total == 0) return stats;
  const uint64_t half = (total + 1) / 2;
  uint64_t acc = 0;
  int median = 0;
  for (int b = 0; b < bins; ++b) {
    acc += hist[b];
    if (acc >= half) {
      median = b;
      break;
    }
  }
  // MAD from the same histogram: grow a window around the median until it holds half, then
  // interpolate inside the last step (|v - median| = m covers [m - 0.5, m + 0.5]).
  uint64_t inside = hist[median];
  uint64_t prev_inside = 0;
  int mad = 0;
  while (inside < half && mad < bins) {
    ++mad;
    prev_inside = inside;
    if (median - mad >= 0) inside += hist[median - mad];
    if (median + mad < bins) inside += hist[median + mad];
  }
  double mad_value;
  if (mad == 0) {
    mad_value = 0.5 * static_cast<double>(half) / std::max<uint64_t>(inside, 1);
  } else {
    const double frac = static_cast<double>(half - prev_inside) /
                        std::max<double>(1.0, static_cast<double>(inside - prev_inside));
    mad_value = mad - 0.5 + frac;
  }
  const double scale = static_cast<double>(1 << shift);
  {
    // Median of |difference|, interpolated inside its bin (bin m covers [m - 0.5, m + 0.5]).
    const uint64_t half_d = (diffs + 1) / 2;
    uint64_t acc_d = 0;
    double med = 0;
    for (int b = 0; b < bins; ++b) {
      const uint64_t before = acc_d;
      acc_d += diff[b];
      if (acc_d >= half_d) {
        const double frac = static_cast<double>(half_d - before) / std::max<uint32_t>(diff[b], 1);
        med = b == 0 ? 0.5 * frac : b - 0.5 + frac;
        break;
      }
    }
    stats.pixel_noise = 1.4826 * std::max(med * scale, 0.25) / std::sqrt(2.0);
  }
  stats.level = (median + (wide ? 0.5 : 0.0)) * scale;
  stats.noise = 1.4826 * std::max(mad_value * scale, 0.25);
  return stats;
}

int ThresholdFor(const Plane& plane, const BackgroundStats& background,
                 const DetectorOptions& options) {
  double unit = plane.max_value / 255.0;
  if (plane.bytes_per_sample == 2) {
    int bits = 8;
    while (bits < 16 && (background.peak >> bits) != 0) ++bits;
    unit = ((1 << bits) - 1) / 255.0;
  }
  double t;
  if (options.threshold > 0) {
    t = options.threshold * unit;
  } else {
    t = background.level +
        std::max(options.threshold_sigmas * background.noise, options.min_contrast * unit);
  }
  return static_cast<int>(std::clamp(std::ceil(t), 1.0, static_cast<double>(plane.max_value)));
}

int BlobDetector::Find(int i) {
  while (runs_[i].parent != i) {
    runs_[i].parent = runs_[runs_[i].parent].parent;
    i = runs_[i].parent;
  }
  return i;
}

// Blob detection in three passes over the runs of samples >= threshold: LabelRuns (runs linked
// into components), SumMoments (moments per component), FilterBlobs (the filters of the options).
Status BlobDetector::Detect(const Plane& plane, const Rect& roi_in, int threshold,
                            std::vector<Blob>* blobs) {
  blobs->clear();
  counts_ = DetectionCounts{};
  const Rect roi = roi_in.Intersect(Rect::Of(plane));
  if (roi.Empty()) return Status::Ok();
  PLUMB_RETURN_IF_ERROR(LabelRuns(plane, roi, std::clamp(threshold, 1, plane.max_value)));
  SumMoments();
  FilterBlobs(plane, roi, blobs);
  return Status::Ok();
}

Status BlobDetector::LabelRuns(const Plane& plane, const Rect& roi, int threshold) {
  const Scanner& scanner = ActiveScanner();
  const int w = roi.Width();
  row_scratch_.resize(static_cast<size_t>(w) + 2);
  runs_.clear();
  int prev_begin = 0;
  int prev_end = 0;  // Runs of row y-1 are runs_[prev_begin, prev_end).
  for (int y = roi.y0; y < roi.y1; ++y) {
    const uint8_t* row = plane.Row(y);
    int n;
    if (plane.bytes_per_sample == 1) {
      n = scanner.scan8(row + roi.x0, w, threshold, row_scratch_.data());
    } else {
      n = scanner.scan16(reinterpret_cast<const uint16_t*>(row) + roi.x0, w, threshold,
                         row_scratch_.data());
    }
    const int begin = static_cast<int>(runs_.size());
    if (n == 0) {
      prev_begin = prev_end = begin;
      continue;
    }
    if (begin + n > options_.max_runs) {
      counts_.runs = begin + n;
      return FailedPrecondition("frame too cluttered: more than " +
                                std::to_string(options_.max_runs) + " runs above threshold " +
                                std::to_string(threshold) + " (threshold too low?)");
    }
    int j = prev_begin;
    for (int k = 0; k < n; ++k) {
      const int x0 = row_scratch_[2 * k] + roi.x0;
      const int x1 = row_scratch_[2 * k + 1] + roi.x0;
      const int self = static_cast<int>(runs_.size());
      runs_.push_back(Run{y, x0, x1, self});
      while (j < prev_end && runs_[j].x1 < x0 - 1) ++j;
      for (int m = j; m < prev_end && runs_[m].x0 <= x1 + 1; ++m) {
        const int a = Find(m);
        const int b = Find(self);
        if (a != b) runs_[std::max(a, b)].parent = std::min(a, b);
      }
    }
    prev_begin = begin;
    prev_end = static_cast<int>(runs_.size());
  }
  counts_.runs = static_cast<int>(runs_.size());
  return Status::Ok();
}

void BlobDetector::SumMoments() {
  blob_of_root_.assign(runs_.size(), -1);
  moments_.clear();
  for (int i = 0; i < static_cast<int>(runs_.size()); ++i) {
    const Run& r = runs_[i];
    const int root = Find(i);
    int b = blob_of_root_[root];
    if (b < 0) {
      b = blob_of_root_[root] = static_cast<int>(moments_.size());
      moments_.push_back(Moments{0, 0, 0, 0, 0, 0, r.x0, r.y, r.x1, r.y});
    }
    Moments& m = moments_[b];
    const double n = r.x1 - r.x0 + 1;
    const double sx = 0.5 * n * (r.x0 + r.x1);
    const double sxx = SumSquares(r.x1) - (r.x0 > 0 ? SumSquares(r.x0 - 1) : 0.0);
    m.n += n;
    m.sx += sx;
    m.sy += n * r.y;
    m.sxx += sxx;
    m.syy += n * r.y * static_cast<double>(r.y);
    m.sxy += sx * r.y;
    m.x0 = std::min(m.x0, r.x0);
    m.x1 = std::max(m.x1, r.x1);
    m.y1 = std::max(m.y1, r.y);
  }
  counts_.components = static_cast<int>(moments_.size());
}

void BlobDetector::FilterBlobs(const Plane& plane, const Rect& roi, std::vector<Blob>* blobs) {
  for (const Moments& m : moments_) {
    Blob blob;
    blob.area = static_cast<int>(m.n);
    blob.bbox = Rect{m.x0, m.y0, m.x1 + 1, m.y1 + 1};
    blob.touches_border =
        m.x0 == 0 || m.y0 == 0 || m.x1 == plane.width - 1 || m.y1 == plane.height - 1;
    blob.touches_roi = m.x0 == roi.x0 || m.y0 == roi.y0 || m.x1 == roi.x1 - 1 || m.y1 == roi.y1 - 1;
    if (blob.area < options_.min_area_px) {
      ++counts_.too_small;
      continue;
    }
    if (blob.area > options_.max_area_px) {
      ++counts_.too_large;
      continue;
    }
    if (options_.reject_border_blobs && blob.touches_border) {
      ++counts_.on_border;
      continue;
    }
    const double mx = m.sx / m.n;
    const double my = m.sy / m.n;
    blob.centroid = Eigen::Vector2d(mx, my);
    // Second moments of the pixel set (plus 1/12 for the extent of each pixel).
    const double cxx = m.sxx / m.n - mx * mx + 1.0 / 12.0;
    const double cyy = m.syy / m.n - my * my + 1.0 / 12.0;
    const double cxy = m.sxy / m.n - mx * my;
    const double tr = cxx + cyy;
    const double disc = std::sqrt(std::max(0.0, 0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy));
    const double l1 = 0.5 * tr + disc;
    const double l2 = 0.5 * tr - disc;
    blob.roundness = l1 > 0 ? std::sqrt(std::max(l2, 0.0) / l1) : 1.0;
    if (blob.roundness < options_.min_roundness) {
      ++counts_.not_round;
      continue;
    }
    blobs->push_back(blob);
  }
}

}  // namespace plumb::tracker
