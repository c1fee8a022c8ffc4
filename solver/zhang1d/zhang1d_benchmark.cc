// SPDX-License-Identifier: Apache-2.0
// The numbers of issue 3: the simulation of Zhang (2004), §2.5.7, repeated over many trials per
// noise level, printed as a table (closed form and refinement errors, failed/stuck trials, the
// Cramer-Rao bound, reported vs empirical standard deviations), then Google Benchmark rows for
// the speed of one calibration (100 and 10 000 instants, one thread) and of the cost functions.
//
//   zhang1d_benchmark [--trials N (default 500)] [--no_table] [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "solver/zhang1d/bead_reprojection.h"
#include "solver/zhang1d/string_reprojection_cost.h"
#include "solver/zhang1d/zhang1d.h"
#include "solver/zhang1d/zhang1d_simulation.h"

namespace plumb {
namespace {

// The four parameters Zhang (2004), §2.5.7, reports: alpha, beta, u0, v0.
constexpr int kReported[4] = {kFx, kFy, kCx, kCy};
constexpr const char* kReportedNames[4] = {"alpha", "beta", "u0", "v0"};

struct Accumulator {
  int n = 0;
  std::array<double, 4> sum_abs{}, sum{}, sum2{}, sum_reported_sd{};
  void Add(const CameraIntrinsics& est, const CameraIntrinsics& truth,
           const std::array<double, kNumIntrinsicParams>* reported_sd) {
    const auto e = est.IntrinsicParams();
    const auto t = truth.IntrinsicParams();
    for (int q = 0; q < 4; ++q) {
      const double d = e[kReported[q]] - t[kReported[q]];
      sum_abs[q] += std::abs(d);
      sum[q] += d;
      sum2[q] += d * d;
      if (reported_sd != nullptr) sum_reported_sd[q] += (*reported_sd)[kReported[q]];
    }
    ++n;
  }
  double MeanAbs(int q) const { return n > 0 ? sum_abs[q] / n : NAN; }
  double EmpiricalSd(int q) const {
    if (n < 2) return NAN;
    const double mean = sum[q] / n;
    return std::sqrt(std::max(0.0, (sum2[q] - n * mean * mean) / (n - 1)));
  }
  double MeanReportedSd(int q) const { return n > 0 ? sum_reported_sd[q] / n : NAN; }
};

// Zhang's closed form as printed (2004, eqs. (2.37)-(2.45), with the extraction's missing
// square restored):
// per instant h from the observed a, b, c with C = lambda_A A + lambda_B B, then
// x = L^2 (V^T V)^-1 V^T 1. Needs the visible fixed point at bead 0 and three beads.
StatusOr<CameraIntrinsics> PrintedClosedForm(const Zhang1dInput& input) {
  const std::vector<double>& d = input.string.bead_distances_m;
  const double length = d[2] - d[0];
  const double lambda_b = (d[1] - d[0]) / length;  // C = (1 - lambda_b) A + lambda_b B.
  const double lambda_a = 1.0 - lambda_b;
  Eigen::MatrixXd v(input.observations.size(), 6);
  for (size_t i = 0; i < input.observations.size(); ++i) {
    const StringObservation& o = input.observations[i];
    const Eigen::Vector3d a = o.uv[0].homogeneous(), c = o.uv[1].homogeneous(),
                          b = o.uv[2].homogeneous();
    const Eigen::Vector3d bc = b.cross(c);
    const Eigen::Vector3d h =
        a + (lambda_a * a.cross(c).dot(bc)) / (lambda_b * bc.dot(bc)) * b;  // (2.39)
    v.row(i) << h[0] * h[0], 2.0 * h[0] * h[1], h[1] * h[1], 2.0 * h[0] * h[2], 2.0 * h[1] * h[2],
        h[2] * h[2];
  }
  const Eigen::VectorXd rhs = Eigen::VectorXd::Constant(v.rows(), length * length);
  const Eigen::Matrix<double, 6, 1> x = (v.transpose() * v).ldlt().solve(v.transpose() * rhs);
  double z = 0.0;
  return IntrinsicsFromConicVector(x, &z);
}

struct LevelResult {
  double sigma = 0.0;
  int trials = 0;
  int closed_form_failed = 0;  // Closed form not real.
  int failed = 0;              // Pipeline did not calibrate.
  int stuck = 0;               // Final cost above the cost at the truth.
  int needed_fallback = 0;     // Trials that refined more than one start.
  int printed_closed_form_failed = 0;
  int plain_lm_stuck = 0;  // Plain LM from the closed form (no direction search, 1 start).
  int plain_lm_failed = 0;
  Accumulator printed_closed_form;  // Zhang's printed formulas on a, b, c.
  Accumulator closed_form;          // Normalized, every bead, combined fixed-point estimate.
  Accumulator plain_lm;
  Accumulator refined;
  std::array<double, 4> crlb_var_sum{};  // Sum over trials of the CRLB variances.
  double CrlbSd(int q) const { return std::sqrt(crlb_var_sum[q] / std::max(1, trials)); }
};

LevelResult RunLevel(double sigma, int trials) {
  LevelResult level;
  level.sigma = sigma;
  Zhang2004SceneOptions so;
  so.noise_px = sigma;
  Zhang1dOptions options;  // The defaults: what a user gets.
  // Zhang's nonlinear procedure (2004, §2.5.5, eq. (2.46)): Levenberg-Marquardt from the closed
  // form alone.
  Zhang1dOptions plain_lm_options;
  plain_lm_options.search_directions = false;
  plain_lm_options.num_fallback_starts = 0;
  plain_lm_options.compute_covariance = false;
  for (int t = 0; t < trials; ++t) {
    const uint64_t seed = 1000003ULL * static_cast<uint64_t>(std::lround(sigma * 100)) + t;
    const Zhang2004Scene scene = SimulateZhang2004Scene(so, seed);
    ++level.trials;
    auto crlb = ComputeZhang1dCovariance(scene.input, scene.hangings, scene.truth, sigma, options);
    if (crlb.ok()) {
      for (int q = 0; q < 4; ++q) {
        const double sd = crlb->camera.intrinsics_stddev[kReported[q]];
        level.crlb_var_sum[q] += sd * sd;
      }
    }
    const double truth_cost = Zhang1dCost(scene.input, scene.hangings, scene.truth);
    auto printed = PrintedClosedForm(scene.input);
    if (printed.ok()) {
      level.printed_closed_form.Add(*printed, so.camera, nullptr);
    } else {
      ++level.printed_closed_form_failed;
    }
    auto plain_lm = CalibrateZhang1d(scene.input, plain_lm_options);
    if (plain_lm.ok() && plain_lm->summary.success) {
      level.plain_lm.Add(plain_lm->state.intrinsics, so.camera, nullptr);
      if (Zhang1dCost(scene.input, scene.hangings, plain_lm->state) > truth_cost * (1.0 + 1e-9)) {
        ++level.plain_lm_stuck;
      }
    } else {
      ++level.plain_lm_failed;
    }
    auto r = CalibrateZhang1d(scene.input, options);
    if (!r.ok() || !r->summary.success) {
      ++level.failed;
      continue;
    }
    if (r->closed_form_ok) {
      level.closed_form.Add(r->closed_form, so.camera, nullptr);
    } else {
      ++level.closed_form_failed;
    }
    if (r->summary.num_starts > 1) ++level.needed_fallback;
    const double cost = Zhang1dCost(scene.input, scene.hangings, r->state);
    if (cost > truth_cost * (1.0 + 1e-9)) ++level.stuck;
    level.refined.Add(r->state.intrinsics, so.camera, &r->covariance.camera.intrinsics_stddev);
  }
  return level;
}

// Prints the table; returns whether every requirement of the issue holds.
bool PrintTable(int trials) {
  const double sigmas[] = {0.1, 0.25, 0.5, 0.75, 1.0};
  const double alpha = 1000.0;  // Errors are relative to alpha, as in Zhang (2004), §2.5.7.
  std::printf(
      "Zhang (2004) §2.5.7 simulation (alpha=beta=1000, gamma=0, u0=320, v0=240, 640x480, stick 70 "
      "cm, fixed "
      "point [0,35,150] cm visible, C the midpoint, 100 orientations theta in [pi/6,5pi/6], phi "
      "in [pi,2pi]), %d trials per sigma. Errors: mean |error| / alpha in %%.\n\n",
      trials);
  std::printf("%5s | %-27s | %-27s | %-27s | %-27s | %-27s | %s\n", "sigma",
              "Zhang closed form (2.45)", "closed form (all beads)", "Zhang LM (2.46), 1 start",
              "refinement (ML)", "CRLB sd", "zcf-x cf-x zLM-stuck fail stuck fbk");
  std::printf("%5s |", "px");
  for (int c = 0; c < 5; ++c) std::printf(" %6s %6s %6s %6s |", "a", "b", "u0", "v0");
  std::printf("\n");
  std::vector<LevelResult> levels;
  for (double s : sigmas) {
    levels.push_back(RunLevel(s, trials));
    const LevelResult& l = levels.back();
    std::printf("%5.2f |", s);
    for (const Accumulator* a : {&l.printed_closed_form, &l.closed_form, &l.plain_lm, &l.refined}) {
      for (int q = 0; q < 4; ++q) std::printf(" %6.3f", 100.0 * a->MeanAbs(q) / alpha);
      std::printf(" |");
    }
    for (int q = 0; q < 4; ++q) std::printf(" %6.3f", 100.0 * l.CrlbSd(q) / alpha);
    std::printf(" | %5d %4d %9d %4d %5d %3d\n", l.printed_closed_form_failed, l.closed_form_failed,
                l.plain_lm_stuck + l.plain_lm_failed, l.failed, l.stuck, l.needed_fallback);
    std::fflush(stdout);
  }
  std::printf(
      "(zcf-x: Zhang's printed closed form not real; cf-x: the closed form of all beads not real; "
      "zLM-stuck: Zhang's plain LM from the closed form stuck (final cost above the cost at "
      "the truth) or failed; fail: not calibrated; stuck: final cost above the cost at the truth; "
      "fbk: trials that needed fallback starts)\n\n");

  bool ok = true;
  std::printf("%5s | %-31s | %-31s | %-31s\n", "sigma", "refined mean|err| / CRLB sd (<=1)",
              "reported sd / empirical sd", "empirical sd / CRLB sd");
  for (const LevelResult& l : levels) {
    std::printf("%5.2f |", l.sigma);
    for (int q = 0; q < 4; ++q) {
      const double ratio = l.refined.MeanAbs(q) / l.CrlbSd(q);
      ok &= ratio <= 1.0;
      std::printf(" %7.3f", ratio);
    }
    std::printf(" |");
    for (int q = 0; q < 4; ++q) {
      const double ratio = l.refined.MeanReportedSd(q) / l.refined.EmpiricalSd(q);
      ok &= ratio >= 0.8 && ratio <= 1.25;
      std::printf(" %7.3f", ratio);
    }
    std::printf(" |");
    for (int q = 0; q < 4; ++q) std::printf(" %7.3f", l.refined.EmpiricalSd(q) / l.CrlbSd(q));
    std::printf("\n");
    ok &= l.stuck == 0 && l.failed == 0;
  }
  std::printf("(columns %s %s %s %s)\n", kReportedNames[0], kReportedNames[1], kReportedNames[2],
              kReportedNames[3]);
  std::printf(
      "requirements (refinement within 1.0 x CRLB, 0 stuck, 0 failed, sd ratio in 0.8..1.25): "
      "%s\n\n",
      ok ? "MET" : "NOT MET");
  std::fflush(stdout);
  return ok;
}

// One calibration (closed form + refinement + covariance, defaults, one thread).
void BM_CalibrateZhang1d(benchmark::State& state) {
  Zhang2004SceneOptions so;
  so.noise_px = 0.5;
  so.num_instants = static_cast<int>(state.range(0));
  const Zhang2004Scene scene = SimulateZhang2004Scene(so, 7);
  Zhang1dOptions options;
  options.num_threads = 1;
  int starts = 0;
  for (auto _ : state) {
    auto r = CalibrateZhang1d(scene.input, options);
    if (!r.ok() || !r->summary.success) {
      state.SkipWithError("calibration failed");
      break;
    }
    starts = r->summary.num_starts;
    benchmark::DoNotOptimize(r->state.intrinsics.fx);
  }
  state.counters["instants"] = static_cast<double>(so.num_instants);
  state.counters["starts"] = starts;
}
BENCHMARK(BM_CalibrateZhang1d)->Arg(100)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond);

// The same with the distortion selection of `plumb solve` (none < k1 < k1k2 < k1k2p1p2).
void BM_CalibrateZhang1dSelectDistortion(benchmark::State& state) {
  Zhang2004SceneOptions so;
  so.noise_px = 0.5;
  so.num_instants = static_cast<int>(state.range(0));
  const Zhang2004Scene scene = SimulateZhang2004Scene(so, 7);
  Zhang1dOptions options;
  options.select_distortion = true;
  options.estimate_distortion = {true, true, true, true, false};
  for (auto _ : state) {
    auto r = CalibrateZhang1d(scene.input, options);
    if (!r.ok() || !r->summary.success) {
      state.SkipWithError("calibration failed");
      break;
    }
    benchmark::DoNotOptimize(r->state.intrinsics.fx);
  }
}
BENCHMARK(BM_CalibrateZhang1dSelectDistortion)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

// Residuals and Jacobians of one instant of 3 beads: the analytic per-instant block against the
// autodiff per-bead functor it replaces.
struct CostFixture {
  double intrinsics[5] = {1000, 1000, 320, 240, 0};
  double fixed_point[3] = {0.0, 0.35, 1.5};
  double direction[3] = {0.6, -0.64, 0.48};
  std::vector<Eigen::Vector2d> px = {{320, 473}, {460, 322}, {580, 200}};
  std::vector<double> d = {0.0, 0.35, 0.7};
};

void BM_StringCostAnalytic(benchmark::State& state) {
  CostFixture f;
  StringReprojectionCost cost(f.px, f.d);
  const double* blocks[] = {f.intrinsics, f.fixed_point, f.direction};
  double r[6], j0[30], j1[18], j2[18];
  double* jac[] = {j0, j1, j2};
  for (auto _ : state) {
    benchmark::DoNotOptimize(cost.Evaluate(blocks, r, jac));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_StringCostAnalytic);

void BM_BeadCostAutodiff(benchmark::State& state) {
  CostFixture f;
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  for (size_t k = 0; k < f.px.size(); ++k) {
    costs.emplace_back(CreateBeadReprojectionCost(f.px[k], f.d[k], false, false));
  }
  const double* blocks[] = {f.intrinsics, f.fixed_point, f.direction};
  double r[2], j0[10], j1[6], j2[6];
  double* jac[] = {j0, j1, j2};
  for (auto _ : state) {
    for (const auto& c : costs) benchmark::DoNotOptimize(c->Evaluate(blocks, r, jac));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_BeadCostAutodiff);

}  // namespace
}  // namespace plumb

int main(int argc, char** argv) {
  int trials = 500;
  bool table = true;
  std::vector<char*> rest = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--trials") == 0 && i + 1 < argc) {
      trials = std::max(2, std::atoi(argv[++i]));
    } else if (std::strcmp(argv[i], "--no_table") == 0) {
      table = false;
    } else {
      rest.push_back(argv[i]);
    }
  }
  int rest_argc = static_cast<int>(rest.size());
  benchmark::Initialize(&rest_argc, rest.data());
  if (benchmark::ReportUnrecognizedArguments(rest_argc, rest.data())) return 2;
  if (table) plumb::PrintTable(trials);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
