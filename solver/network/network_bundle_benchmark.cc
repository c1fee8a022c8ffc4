// SPDX-License-Identifier: Apache-2.0
// Benchmark of the network calibration (CalibrateNetwork, the multi-camera `plumb solve`),
// printing tables: accuracy against the Cramér-Rao bound on simulated 8-camera rooms (one and
// four hangings, with and without 2 % outliers), reported standard deviations against the
// empirical spread over seeds, bead spacing from free triangulation, and speed and memory of
// 16 cameras x N instants x 5 beads for N, 2N, 4N; a free-moving wand (string.motion: free) in
// an 8-camera room (--section wand).
//
// usage: network_bundle_benchmark [--seeds S] [--first-seed S0] [--instants N]
//                                 [--speed-instants N] [--section accuracy|speed|all]
//                                 [--threads T] [--config 0-3] [--verbose] [--speed-single]
//                                 [--linear-solver sparse|dense|iterative]
//                                 [--section time|time-speed|time-z2] [--time-seeds S]
//                                 [--time-instants N] [--time-speed-instants N]
//                                 [--section wand] [--wand-seeds S] [--wand-instants N]
//                                 [--wand-cameras C] [--section wand-start]
//                                 [--section wand-time] [--wand-time-instants N]
//                                 [--motion-window W] [--motion-degree 2|3] [--z2-draws D]
#include <sys/resource.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "solver/logging.h"
#include "solver/math/geometry.h"
#include "solver/network/network_calibrate.h"
#include "solver/network/network_covariance.h"
#include "solver/network/network_test_util.h"
#include "solver/network/wand_init.h"

namespace plumb {
namespace {

using testing::RoomSpec;

struct Args {
  int seeds = 20;
  int instants = 1500;
  int speed_instants = 750;  // N of t(N), t(2N), t(4N).
  int threads = 0;
  int first_seed = 100;
  bool speed_single = false;  // Only N (for profiling), not 2N and 4N.
  std::string linear_solver = "default";
  int init_instants = -1;        // NetworkInitOptions.max_instants_per_camera (-1: default).
  double init_tolerance = -1.0;  // Zhang1dOptions.function_tolerance of the starts.  // sparse |
                                 // dense | iterative for the speed section.
  int only_config = -1;          // Index into the accuracy configs, -1 = all.
  bool verbose = false;  // One diagnostic line per seed (cost at the estimate vs. at the truth).
  std::string section = "all";
  int time_seeds = 3;              // --time-seeds: seeds per case of the time section.
  int time_instants = 300;         // --time-instants.
  int time_speed_instants = 3000;  // --time-speed-instants.
  int wand_seeds = 5;              // --wand-seeds.
  int wand_instants = 1500;        // --wand-instants.
  int wand_cameras = 8;            // --wand-cameras.
  int wand_time_instants = 600;    // --wand-time-instants: the wand-time section, at 60 fps.
  int motion_window = 0;  // --motion-window: NetworkBundleOptions.motion_window (0: default).
  int motion_degree = 0;  // --motion-degree: NetworkBundleOptions.motion_degree (0: default).
  int z2_draws = 5;       // --z2-draws: noise draws per scene of time-z2 (0: noise-free only).
};

double PeakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

// The parameter groups of the tables.
enum Group { kGFocal, kGPrincipal, kGRadial, kGTangential, kGRotation, kGTranslation, kNumGroups };
const char* kGroupNames[kNumGroups] = {"fx fy", "cx cy",    "k1 k2",
                                       "p1 p2", "rotation", "translation"};

int GroupOf(int param) {
  switch (param) {
    case kParamFx:
    case kParamFy:
      return kGFocal;
    case kParamCx:
    case kParamCy:
      return kGPrincipal;
    case kParamK1:
    case kParamK2:
    case kParamK3:
      return kGRadial;
    case kParamP1:
    case kParamP2:
      return kGTangential;
    case kParamRx:
    case kParamRy:
    case kParamRz:
      return kGRotation;
    case kParamTx:
    case kParamTy:
    case kParamTz:
      return kGTranslation;
    default:
      return -1;
  }
}

// Sums of squared normalised errors per group.
struct ZStats {
  double sum_sq[kNumGroups] = {};
  int n[kNumGroups] = {};
  double all_sum_sq = 0.0;
  int all_n = 0;
  double worst = 0.0;

  void Add(int group, double z) {
    if (group < 0 || !std::isfinite(z)) return;
    sum_sq[group] += z * z;
    ++n[group];
    all_sum_sq += z * z;
    ++all_n;
    worst = std::max(worst, std::abs(z));
  }
  double Mean(int g) const { return n[g] ? sum_sq[g] / n[g] : std::nan(""); }
  double MeanAll() const { return all_n ? all_sum_sq / all_n : std::nan(""); }
};

struct ConfigResult {
  int runs = 0, failures = 0;
  ZStats crlb;      // error / CRLB sd.
  ZStats reported;  // error / reported sd.
  double crlb_sd_sum[kNumGroups] = {};
  int crlb_sd_n[kNumGroups] = {};
  double spacing_pct = 0.0, spacing_mm = 0.0;
  int injected = 0, missed = 0, false_flags = 0;
  double seconds = 0.0;
  double rms_px = 0.0;
  std::string weak_example;
  std::vector<double> per_run_mean_z2;
};

// One line per seed: the normalised error, the bundle's final cost against the least-squares
// optimum reached from the truth over the same inliers (a lower cost there = the solver stopped
// in another minimum or short of the optimum), iterations, and the worst parameter.
void PrintSeedDiagnosis(uint64_t seed, const NetworkCalibrationResult& r,
                        const BundleProblem& truth, const NetworkCovarianceOptions& bound_options,
                        const ZStats& run, const BundleProblem& est_g, const BundleProblem& truth_g,
                        const NetworkCovariance& bound) {
  BundleProblem from_truth = truth;
  from_truth.observations.clear();
  for (size_t j = 0; j < truth.observations.size(); ++j) {
    if (r.problem.observations[j].inlier) from_truth.observations.push_back(truth.observations[j]);
  }
  for (size_t c = 0; c < from_truth.cameras.size(); ++c) {
    from_truth.cameras[c].active = r.problem.cameras[c].active;
  }
  // The truth's gauge frame is the bundle's up to the world frame: start from the truth in the
  // estimate's gauge camera frame.
  from_truth = testing::InGaugeFrame(from_truth, r.gauge_camera);
  NetworkBundleOptions o;
  o.parameterization = bound_options.parameterization;
  o.loss = RobustLoss::kNone;
  o.max_outlier_rounds = 0;
  o.num_threads = bound_options.num_threads;
  double truth_start = 0.0;
  for (const BundleObservation& ob : from_truth.observations) {
    Eigen::Vector2d res;
    if (from_truth.Residual(ob, &res)) truth_start += 0.5 * res.squaredNorm();
  }
  StatusOr<NetworkBundleSummary> t = SolveNetworkBundle(o, &from_truth);
  // Continued from the estimate with tight tolerances: reaching the cost of the truth's optimum
  // means the solver had stopped short; staying above it means another minimum.
  BundleProblem again = r.problem;
  again.observations.clear();
  for (const BundleObservation& ob : r.problem.observations) {
    if (ob.inlier) again.observations.push_back(ob);
  }
  NetworkBundleOptions tight = o;
  tight.parameterization.gauge_camera = r.gauge_camera;
  tight.function_tolerance = 1e-14;
  tight.parameter_tolerance = 1e-14;
  tight.gradient_tolerance = 1e-16;
  tight.max_iterations = 500;
  if (const char* ls = std::getenv("PLUMB_BENCH_LS")) {
    tight.linear_solver = ls[0] == 'd'   ? BundleLinearSolver::kDenseSchur
                          : ls[0] == 'i' ? BundleLinearSolver::kIterativeSchur
                                         : BundleLinearSolver::kSparseSchur;
  }
  if (std::getenv("PLUMB_BENCH_DEBUG")) SetLogLevel(LogLevel::kDebug);
  StatusOr<NetworkBundleSummary> a = SolveNetworkBundle(tight, &again);
  SetLogLevel(LogLevel::kError);
  // Instants whose estimated direction is far from the truth, by the number of cameras that
  // saw them.
  std::map<int, int> bad_by_views;
  {
    std::vector<std::set<int>> views(est_g.instants.size());
    for (const BundleObservation& ob : est_g.observations) {
      if (ob.inlier) views[ob.instant].insert(ob.camera);
    }
    for (size_t i = 0; i < est_g.instants.size(); ++i) {
      const double angle = std::acos(
          std::clamp(est_g.instants[i].direction.dot(truth_g.instants[i].direction), -1.0, 1.0));
      if (angle > 0.01) ++bad_by_views[static_cast<int>(views[i].size())];
    }
  }
  std::string bad;
  for (const auto& [v, n] : bad_by_views) {
    bad += " " + std::to_string(n) + "@" + std::to_string(v) + "cams";
  }
  int worst_c = -1, worst_k = -1;
  double worst_z = 0.0;
  for (size_t c = 0; c < est_g.cameras.size(); ++c) {
    if (!est_g.cameras[c].active) continue;
    const auto e = testing::CameraErrors(est_g.cameras[c], truth_g.cameras[c]);
    for (int k = 0; k < kNumCameraParams; ++k) {
      const double sd = bound.StdDev(static_cast<int>(c), k);
      if (sd > 0.0 && std::abs(e[k] / sd) > std::abs(worst_z)) {
        worst_z = e[k] / sd;
        worst_c = static_cast<int>(c);
        worst_k = k;
      }
    }
  }
  std::printf(
      "seed %3d E[z2] %8.3f  worst z %8.2f (cam %d %s)  cost %.3f  LS-from-truth %.3f (truth "
      "%.3f)  continued %.3f (%d it)  it %d passes %d outl %d  bad directions:%s\n",
      static_cast<int>(seed), run.MeanAll(), worst_z, worst_c,
      worst_k >= 0 ? CameraParamName(worst_k) : "-", r.bundle.final_cost,
      t.ok() ? t->final_cost : std::nan(""), truth_start, a.ok() ? a->final_cost : std::nan(""),
      a.ok() ? a->iterations : 0, r.bundle.iterations, r.bundle.passes, r.bundle.num_outliers,
      bad.empty() ? " none" : bad.c_str());
  if (run.MeanAll() > 3.0) {
    for (size_t c = 0; c < est_g.cameras.size(); ++c) {
      if (!est_g.cameras[c].active) continue;
      const auto e = testing::CameraErrors(est_g.cameras[c], truth_g.cameras[c]);
      std::printf("   cam %zu:", c);
      for (int k = 0; k < kNumCameraParams; ++k) {
        const double sd = bound.StdDev(static_cast<int>(c), k);
        if (sd > 0.0) std::printf(" %s %.1f", CameraParamName(k), e[k] / sd);
      }
      std::printf("  | skew %.4g", est_g.cameras[c].intrinsics.skew);
      std::printf("  | p1 %.3g p2 %.3g k1 %.3g k2 %.3g\n", truth_g.cameras[c].intrinsics.dist[2],
                  truth_g.cameras[c].intrinsics.dist[3], truth_g.cameras[c].intrinsics.dist[0],
                  truth_g.cameras[c].intrinsics.dist[1]);
    }
    double max_angle = 0.0;
    for (size_t i = 0; i < est_g.instants.size(); ++i) {
      max_angle =
          std::max(max_angle,
                   std::acos(std::clamp(
                       est_g.instants[i].direction.dot(truth_g.instants[i].direction), -1.0, 1.0)));
    }
    std::printf("   max direction error %.4f rad\n", max_angle);
    // Cost along the straight path from the estimate to the optimum reached from the truth
    // (both in the gauge frame): a barrier = two separate minima.
    if (t.ok()) {
      BundleProblem opt_g = testing::InGaugeFrame(from_truth, r.gauge_camera);
      const char* names[] = {"all",  "cameras", "fixed points", "directions",
                             "intr", "dist",    "rot",          "trans"};
      for (int part = 0; part < 8; ++part) {
        std::printf("   path cost (%s):", names[part]);
        for (int step = 0; step <= 10; ++step) {
          const double w = step / 10.0;
          const double wi = part <= 1 || part == 4 ? w : 0.0, wk = part <= 1 || part == 5 ? w : 0.0,
                       wr = part <= 1 || part == 6 ? w : 0.0, wt = part <= 1 || part == 7 ? w : 0.0;
          const double wf = part == 0 || part == 2 ? w : 0.0, wd = part == 0 || part == 3 ? w : 0.0;
          BundleProblem mix = est_g;
          for (size_t c = 0; c < mix.cameras.size(); ++c) {
            CameraIntrinsics& k = mix.cameras[c].intrinsics;
            const CameraIntrinsics& ko = opt_g.cameras[c].intrinsics;
            auto pa = k.IntrinsicParams();
            const auto pb = ko.IntrinsicParams();
            for (size_t q = 0; q < pa.size(); ++q) pa[q] = (1 - wi) * pa[q] + wi * pb[q];
            k.SetIntrinsicParams(pa.data());
            for (int q = 0; q < 5; ++q) k.dist[q] = (1 - wk) * k.dist[q] + wk * ko.dist[q];
            Rigid3d& m = mix.cameras[c].cam_from_world;
            m.rotation = m.rotation.slerp(wr, opt_g.cameras[c].cam_from_world.rotation);
            m.translation =
                (1 - wt) * m.translation + wt * opt_g.cameras[c].cam_from_world.translation;
          }
          for (size_t h = 0; h < mix.fixed_points.size(); ++h) {
            mix.fixed_points[h] = (1 - wf) * mix.fixed_points[h] + wf * opt_g.fixed_points[h];
          }
          for (size_t i = 0; i < mix.instants.size(); ++i) {
            mix.instants[i].direction =
                ((1 - wd) * mix.instants[i].direction + wd * opt_g.instants[i].direction)
                    .normalized();
          }
          double cost = 0.0;
          for (const BundleObservation& ob : mix.observations) {
            Eigen::Vector2d res;
            if (ob.inlier && mix.Residual(ob, &res)) cost += 0.5 * res.squaredNorm();
          }
          std::printf(" %.2f", cost);
        }
        std::printf("\n");
      }
    }
  }
  std::fflush(stdout);
}

void RunConfig(const Args& args, int hangings, double outliers, ConfigResult* out) {
  for (int s = 0; s < args.seeds; ++s) {
    RoomSpec spec;
    spec.num_cameras = 8;
    spec.num_instants = args.instants;
    spec.num_hangings = hangings;
    spec.noise_px = 0.3;
    spec.outlier_fraction = outliers;
    spec.seed = args.first_seed + s;
    StatusOr<testing::SimulatedRoom> room = testing::SimulateRoom(spec);
    if (!room.ok()) {
      std::fprintf(stderr, "simulation failed: %s\n", room.status().ToString().c_str());
      ++out->failures;
      continue;
    }
    NetworkCalibrationOptions options;
    options.bundle.num_threads = args.threads;
    options.init.num_threads = args.threads;
    const auto t0 = std::chrono::steady_clock::now();
    if (std::getenv("PLUMB_BENCH_DEBUG_SOLVE")) SetLogLevel(LogLevel::kDebug);
    StatusOr<NetworkCalibrationResult> r = CalibrateNetwork(room->observations.dataset, options);
    SetLogLevel(LogLevel::kError);
    out->seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!r.ok() || !r->has_covariance) {
      std::fprintf(stderr, "seed %d: %s\n", s,
                   r.ok() ? "no covariance" : r.status().ToString().c_str());
      ++out->failures;
      continue;
    }
    ++out->runs;
    const int gauge = r->gauge_camera;
    const BundleProblem truth = testing::TruthProblem(*room);
    const BundleProblem truth_g = testing::InGaugeFrame(truth, gauge);
    const BundleProblem est_g = testing::InGaugeFrame(r->problem, gauge);
    NetworkCovarianceOptions bound_options;
    bound_options.parameterization = options.parameterization;
    bound_options.parameterization.gauge_camera = gauge;
    bound_options.sigma_px = spec.noise_px;
    bound_options.num_threads = args.threads;
    StatusOr<NetworkCovariance> bound = ComputeNetworkCovariance(truth_g, bound_options);
    if (!bound.ok()) {
      std::fprintf(stderr, "seed %d: bound: %s\n", s, bound.status().ToString().c_str());
      ++out->failures;
      continue;
    }
    ZStats run;
    for (size_t c = 0; c < est_g.cameras.size(); ++c) {
      if (!est_g.cameras[c].active) continue;
      const auto e = testing::CameraErrors(est_g.cameras[c], truth_g.cameras[c]);
      for (int k = 0; k < kNumCameraParams; ++k) {
        const double sd = bound->StdDev(static_cast<int>(c), k);
        const double rep = r->covariance.StdDev(static_cast<int>(c), k);
        if (sd <= 0.0) continue;
        out->crlb.Add(GroupOf(k), e[k] / sd);
        run.Add(GroupOf(k), e[k] / sd);
        if (rep > 0.0) out->reported.Add(GroupOf(k), e[k] / rep);
        out->crlb_sd_sum[GroupOf(k)] += sd;
        ++out->crlb_sd_n[GroupOf(k)];
      }
    }
    out->per_run_mean_z2.push_back(run.MeanAll());
    if (args.verbose)
      PrintSeedDiagnosis(spec.seed, *r, truth, bound_options, run, est_g, truth_g, *bound);
    out->spacing_pct += r->quality.spacing.std_over_mean_pct;
    out->spacing_mm += r->quality.spacing.rms_error_mm;
    out->rms_px += r->calibration.rms_px;
    for (size_t j = 0; j < truth.observations.size(); ++j) {
      const bool outlier = !truth.observations[j].inlier;
      out->injected += outlier;
      out->missed += outlier && r->problem.observations[j].inlier;
      out->false_flags += !outlier && !r->problem.observations[j].inlier;
    }
    if (s == 0) {
      for (size_t c = 0; c < r->quality.cameras.size(); ++c) {
        const CameraQuality& q = r->quality.cameras[c];
        if (q.weak_parameters.empty()) continue;
        out->weak_example += " " + room->observations.dataset.rig.cameras[c].id + ":";
        for (const std::string& w : q.weak_parameters) out->weak_example += " " + w;
      }
      if (!r->next_hangings.suggestions.empty()) {
        out->weak_example += " | next hanging: " + r->next_hangings.summary.message;
      }
    }
  }
}

void PrintAccuracy(const Args& args) {
  struct Config {
    const char* name;
    int hangings;
    double outliers;
  };
  const Config configs[] = {{"1 hanging", 1, 0.0},
                            {"4 hangings", 4, 0.0},
                            {"1 hanging, 2% outliers", 1, 0.02},
                            {"4 hangings, 2% outliers", 4, 0.02}};
  std::printf(
      "\n== Accuracy: 8 cameras 1280x1024 with distortion, %d instants, 4 beads, sigma 0.3 px, "
      "%d seeds each ==\n",
      args.instants, args.seeds);
  std::printf(
      "CRLB: Fisher information at the truth, directions eliminated, gauge = the solver's gauge "
      "camera;\nz = (estimate - truth) / sd over intrinsics, distortion and poses relative to "
      "the gauge.\n\n");
  std::vector<ConfigResult> results(std::size(configs));
  for (size_t i = 0; i < std::size(configs); ++i) {
    if (args.only_config >= 0 && static_cast<int>(i) != args.only_config) continue;
    if (args.verbose) std::printf("-- %s\n", configs[i].name);
    RunConfig(args, configs[i].hangings, configs[i].outliers, &results[i]);
  }
  std::printf("%-26s %5s %8s %8s %8s %8s %8s %8s %8s %8s\n", "config", "runs", "E[z2]", "max|z|",
              "worst1", "spc %", "spc mm", "rms px", "s/solve", "peakMB");
  for (size_t i = 0; i < std::size(configs); ++i) {
    const ConfigResult& r = results[i];
    const double n = std::max(1, r.runs);
    const double worst_run =
        r.per_run_mean_z2.empty()
            ? std::nan("")
            : *std::max_element(r.per_run_mean_z2.begin(), r.per_run_mean_z2.end());
    std::printf("%-26s %5d %8.3f %8.2f %8.3f %8.4f %8.3f %8.4f %8.3f %8.0f\n", configs[i].name,
                r.runs, r.crlb.MeanAll(), r.crlb.worst, worst_run, r.spacing_pct / n,
                r.spacing_mm / n, r.rms_px / n, r.seconds / std::max(1, r.runs + r.failures),
                PeakRssMb());
  }
  std::printf(
      "(E[z2]: mean of z^2 over all parameters and seeds, goal <= 1.5; worst1: the "
      "largest per-seed mean; spc: bead spacing std/mean and rms error, goal <= 0.3 %%)\n");

  std::printf(
      "\nPer parameter group: mean z^2 against the CRLB, mean CRLB sd, and reported sd / "
      "empirical spread = 1 / rms(error / reported sd) (goal 0.7-1.4)\n");
  std::printf("%-26s", "config");
  for (int g = 0; g < kNumGroups; ++g) std::printf(" %20s", kGroupNames[g]);
  std::printf("\n");
  for (size_t i = 0; i < std::size(configs); ++i) {
    const ConfigResult& r = results[i];
    std::printf("%-26s", configs[i].name);
    for (int g = 0; g < kNumGroups; ++g)
      std::printf("   z2 %-6.3f sd %-6.2g", r.crlb.Mean(g),
                  r.crlb_sd_n[g] ? r.crlb_sd_sum[g] / r.crlb_sd_n[g] : 0.0);
    std::printf("\n%-26s", "");
    for (int g = 0; g < kNumGroups; ++g) {
      std::printf("   rep/emp %-10.3f", 1.0 / std::sqrt(r.reported.Mean(g)));
    }
    std::printf("\n");
  }
  std::printf("%-26s %10s\n", "config", "rep/emp (all)");
  for (size_t i = 0; i < std::size(configs); ++i) {
    std::printf("%-26s %10.3f\n", configs[i].name, 1.0 / std::sqrt(results[i].reported.MeanAll()));
  }
  std::printf("\nOutliers (2%% injected, 20-200 px): flagged / missed / false flags\n");
  for (size_t i = 2; i < std::size(configs); ++i) {
    const ConfigResult& r = results[i];
    std::printf("%-26s injected %6d  missed %4d  false flags %4d\n", configs[i].name, r.injected,
                r.missed, r.false_flags);
  }
  std::printf("\nWeak parameters and suggestion (first seed):\n");
  for (size_t i = 0; i < 2; ++i) {
    std::printf("%-12s%s\n", configs[i].name,
                results[i].weak_example.empty() ? " none" : results[i].weak_example.c_str());
  }
}

void PrintSpeed(const Args& args) {
  std::printf("\n== Speed: 16 cameras, 5 beads, sigma 0.3 px, whole CalibrateNetwork ==\n");
  std::printf("%8s %10s %9s %9s %9s %9s %9s %9s %9s %9s %8s\n", "instants", "beads", "init s",
              "bundle s", "cov s", "quality s", "next s", "total s", "cpu s", "cpu/1000i",
              "peakMB");
  for (int factor : {1, 2, 4}) {
    if (args.speed_single && factor > 1) break;
    RoomSpec spec;
    spec.num_cameras = 16;
    spec.num_instants = args.speed_instants * factor;
    spec.bead_distances_m = {0.2, 0.4, 0.6, 0.8, 1.0};
    spec.noise_px = 0.3;
    spec.seed = 3;
    StatusOr<testing::SimulatedRoom> room = testing::SimulateRoom(spec);
    if (!room.ok()) {
      std::printf("simulation failed: %s\n", room.status().ToString().c_str());
      return;
    }
    NetworkCalibrationOptions options;
    options.bundle.num_threads = args.threads;
    options.init.num_threads = args.threads;
    if (args.init_instants >= 0) options.init.max_instants_per_camera = args.init_instants;
    if (args.init_tolerance > 0) options.init.zhang.function_tolerance = args.init_tolerance;
    if (args.linear_solver == "sparse") {
      options.bundle.linear_solver = BundleLinearSolver::kSparseSchur;
    } else if (args.linear_solver == "dense") {
      options.bundle.linear_solver = BundleLinearSolver::kDenseSchur;
    } else if (args.linear_solver == "iterative") {
      options.bundle.linear_solver = BundleLinearSolver::kIterativeSchur;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t cpu0 = std::clock();
    if (std::getenv("PLUMB_BENCH_DEBUG_SOLVE")) SetLogLevel(LogLevel::kDebug);
    StatusOr<NetworkCalibrationResult> r = CalibrateNetwork(room->observations.dataset, options);
    SetLogLevel(LogLevel::kError);
    const double cpu = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!r.ok()) {
      std::printf("%8d failed: %s\n", spec.num_instants, r.status().ToString().c_str());
      continue;
    }
    std::printf("%8d %10zu %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %8.0f\n",
                spec.num_instants, room->observations.dataset.points.size(), r->init_seconds,
                r->bundle_seconds, r->covariance_seconds, r->quality_seconds,
                r->next_hanging_seconds, total, cpu, 1000.0 * cpu / spec.num_instants, PeakRssMb());
    if (args.verbose) std::printf("         %s\n", r->bundle.message.c_str());
    if (args.verbose)
      std::printf("         next hanging: %s\n", r->next_hangings.summary.message.c_str());
  }
  std::printf(
      "(stage columns: wall seconds; next s: where to hang the string next, all candidates; cpu s: "
      "process CPU time of the whole solve, all threads; "
      "peakMB: the process' peak resident set so far, simulation included)\n");
}

// --- The continuous-time model (issue 11).

// The motion fit's window and degree from the command line (0: the default).
void ApplyMotionArgs(const Args& args, NetworkBundleOptions* bundle) {
  if (args.motion_window > 0) bundle->motion_window = args.motion_window;
  if (args.motion_degree > 0) bundle->motion_degree = args.motion_degree;
}

struct TimeCase {
  const char* name;
  bool free_running;
  double line_delay_ns;
  double rate_hz;
  bool model;
  int64_t latency_spread_ns = 8'000'000;  // Free running: stamp latencies within +-this.
  bool own_counters = false;              // Every camera numbers its instants from its own start.
};

// The cases of the time section.
const TimeCase kTimeCases[] = {
    {"synchronized 60 fps, sync model", false, 0.0, 60.0, false},
    {"synchronized 60 fps, time model", false, 0.0, 60.0, true},
    {"free running 60 fps, sync model", true, 0.0, 60.0, false},
    {"free running 60 fps, time model", true, 0.0, 60.0, true},
    {"rolling 25 us/row 30 fps, sync", true, 25000.0, 30.0, false},
    {"rolling 25 us/row 30 fps, time", true, 25000.0, 30.0, true},
    {"free +-150 ms, own counters, time", true, 0.0, 60.0, true, 150'000'000, true},
};

// The room's observations as the case gives them: with own counters, every camera's instants
// numbered from its own start.
Dataset CaseData(const TimeCase& tc, const testing::SimulatedRoom& room) {
  Dataset data = room.observations.dataset;
  for (BeadPoint& p : data.points) {
    if (tc.own_counters) p.instant = InstantId(p.instant.value() + 7919 * p.camera.value());
  }
  return data;
}

// Per case, over the seeds: mean (error / CRLB sd)^2 (the bound: the synchronized room's
// Cramer-Rao bound at the truth, sigma known) and mean (error / reported sd)^2 over the 16
// camera parameters, the RMS focal (% of f), rotation (deg) and centre (mm) errors next to the
// bound's RMS sd, the largest offset error (us, and in reported sd), the mean (offset error /
// reported sd)^2 over the estimated offsets (dt z2), the largest line-delay error (%), and the
// wall time of the bundle stage.
void PrintTime(const Args& args) {
  std::printf(
      "\n== Continuous time: 5 cameras, %d instants, 4 beads, sigma 0.3 px, %d seeds ==\n"
      "(free running: phases uniform over a frame period, +-8 ms stamp latencies; bound: the "
      "synchronized CRLB of the same room)\n",
      args.time_instants, args.time_seeds);
  std::printf("%-34s %6s %6s %8s %8s %8s %8s %8s %8s %8s %8s %7s %7s %8s\n", "case", "z2crlb",
              "z2rep", "f err%", "f bnd%", "rot deg", "rot bnd", "pos mm", "pos bnd", "dt us",
              "dt/sd", "dt z2", "l err%", "bundle s");
  for (const TimeCase& tc : kTimeCases) {
    ZStats crlb, reported;
    double f_sq = 0, fb_sq = 0, rot_sq = 0, rotb_sq = 0, pos_sq = 0, posb_sq = 0, bundle_s = 0;
    int nf = 0, nr = 0, runs = 0;
    double dt_max = 0, dt_z_max = 0, l_max = 0, dt_z2 = 0;
    int dt_n = 0;
    for (int s = 0; s < args.time_seeds; ++s) {
      RoomSpec spec;
      spec.num_cameras = 5;
      spec.num_instants = args.time_instants;
      spec.noise_px = 0.3;
      spec.instant_rate_hz = tc.rate_hz;
      spec.free_running = tc.free_running;
      spec.line_delay_ns = tc.line_delay_ns;
      spec.seed = args.first_seed + s;
      spec.latency_spread_ns = tc.latency_spread_ns;
      StatusOr<testing::SimulatedRoom> room = testing::SimulateRoom(spec);
      if (!room.ok()) continue;
      NetworkCalibrationOptions options;
      options.bundle.num_threads = args.threads;
      options.init.num_threads = args.threads;
      options.continuous_time = tc.model;
      ApplyMotionArgs(args, &options.bundle);
      StatusOr<NetworkCalibrationResult> r = CalibrateNetwork(CaseData(tc, *room), options);
      if (!r.ok() || !r->has_covariance) continue;
      ++runs;
      bundle_s += r->bundle_seconds;
      const int gauge = r->gauge_camera;
      const BundleProblem truth_g = testing::InGaugeFrame(testing::TruthProblem(*room), gauge);
      const BundleProblem est_g = testing::InGaugeFrame(r->problem, gauge);
      NetworkCovarianceOptions bound_options;
      bound_options.parameterization = options.parameterization;
      bound_options.parameterization.gauge_camera = gauge;
      bound_options.sigma_px = spec.noise_px;
      bound_options.num_threads = args.threads;
      StatusOr<NetworkCovariance> bound = ComputeNetworkCovariance(truth_g, bound_options);
      if (!bound.ok()) continue;
      for (size_t c = 0; c < est_g.cameras.size(); ++c) {
        if (!est_g.cameras[c].active) continue;
        const auto e = testing::CameraErrors(est_g.cameras[c], truth_g.cameras[c]);
        const int ci = static_cast<int>(c);
        for (int k = 0; k < kNumCameraParams; ++k) {
          const double sd = bound->StdDev(ci, k), rep = r->covariance.StdDev(ci, k);
          if (sd > 0.0) crlb.Add(GroupOf(k), e[k] / sd);
          if (rep > 0.0) reported.Add(GroupOf(k), e[k] / rep);
        }
        const double f = truth_g.cameras[c].intrinsics.fx;
        for (int k : {kParamFx, kParamFy}) {
          f_sq += std::pow(100.0 * e[k] / f, 2);
          fb_sq += std::pow(100.0 * bound->StdDev(ci, k) / f, 2);
          ++nf;
        }
        if (ci == gauge) continue;
        // Rotation angle and centre error; the bound's RMS sd of the three components, summed.
        const Rigid3d& te = est_g.cameras[c].cam_from_world;
        const Rigid3d& tt = truth_g.cameras[c].cam_from_world;
        rot_sq +=
            std::pow(Eigen::Vector3d(e[kParamRx], e[kParamRy], e[kParamRz]).norm() / kDegToRad, 2);
        pos_sq += std::pow(1e3 * (te.Inverse().translation - tt.Inverse().translation).norm(), 2);
        double rb = 0, pb = 0;
        const Eigen::Matrix<double, 6, 6> pc = bound->PoseCovariance(ci);
        const Eigen::Matrix3d rt = tt.RotationMatrix().transpose();
        // Centre c = -R^T t: its covariance from the pose covariance (left rotation vector w,
        // translation t): dc = -R^T [t]x dw - R^T dt.
        Eigen::Matrix<double, 3, 6> jc;
        jc << -rt * CrossProductMatrix(tt.translation), -rt;
        for (int k = 0; k < 3; ++k) rb += pc(k, k);
        pb = (jc * pc * jc.transpose()).trace();
        rotb_sq += rb / (kDegToRad * kDegToRad);
        posb_sq += 1e6 * pb;
        ++nr;
      }
      if (r->problem.continuous_time) {
        const std::vector<double> truth_dt =
            testing::TrueTimeOffsetsNs(*room, r->problem.time_reference_camera);
        for (size_t c = 0; c < truth_dt.size(); ++c) {
          const CameraCalibration& cc = r->calibration.cameras[c];
          if (std::isnan(cc.time_offset_ns)) continue;
          const double err = cc.time_offset_ns - truth_dt[c];
          dt_max = std::max(dt_max, std::abs(err) * 1e-3);
          if (cc.time_offset_stddev_ns > 0) {
            dt_z_max = std::max(dt_z_max, std::abs(err) / cc.time_offset_stddev_ns);
            dt_z2 += std::pow(err / cc.time_offset_stddev_ns, 2);
            ++dt_n;
          }
          if (tc.line_delay_ns > 0 && !std::isnan(cc.line_delay_ns)) {
            l_max = std::max(l_max, 100.0 * std::abs(cc.line_delay_ns / tc.line_delay_ns - 1.0));
          }
        }
      }
    }
    if (runs == 0) {
      std::printf("%-34s failed\n", tc.name);
      continue;
    }
    auto rms = [](double sq, int n) { return n ? std::sqrt(sq / n) : std::nan(""); };
    std::printf(
        "%-34s %6.2f %6.2f %8.4f %8.4f %8.4f %8.4f %8.2f %8.2f %8.1f %8.2f %7.2f %7.2f %8.2f\n",
        tc.name, crlb.MeanAll(), reported.MeanAll(), rms(f_sq, nf), rms(fb_sq, nf), rms(rot_sq, nr),
        rms(rotb_sq, nr), rms(pos_sq, nr), rms(posb_sq, nr), tc.model ? dt_max : std::nan(""),
        tc.model ? dt_z_max : std::nan(""), dt_n ? dt_z2 / dt_n : std::nan(""),
        tc.model && tc.line_delay_ns > 0 ? l_max : std::nan(""), bundle_s / runs);
  }
}

// The offsets' error split into the estimator's bias and its scatter (issue 11: the reported sd
// is too small). Per scene (seed) and camera: the error with noise-free observations (the bias of
// the estimator, model and motion fit included: no noise), then `draws` noise draws of the same
// scene: the mean error over the draws, their scatter (sd over the draws) and the mean reported
// sd. Printed: mean z^2 (error / reported sd)^2 over all and the largest |z|, the noise-free
// bias^2 / sd^2, the
// scatter^2 / reported sd^2 (1 when the covariance describes the noise), the squared mean error
// over the draws / sd^2 (the part that does not average out).
void PrintTimeZ2(const Args& args) {
  const int draws = std::max(0, args.z2_draws);
  std::printf(
      "\n== Offset z^2 split: 5 cameras, %d instants, 0.3 px, %d scenes x (noise-free + %d noise "
      "draws) ==\n",
      args.time_instants, args.time_seeds, draws);
  std::printf("%-32s %7s %7s %9s %9s %9s %9s %8s\n", "case", "z2", "max|z|", "bias0 us",
              "bias0^2/v", "scat^2/v", "mean^2/v", "sd us");
  const TimeCase cases[] = {
      {"synchronized 60 fps, time model", false, 0.0, 60.0, true},
      {"free running 60 fps, time model", true, 0.0, 60.0, true},
      {"free running 30 fps, time model", true, 0.0, 30.0, true},
      {"rolling 25 us/row 30 fps, time", true, 25000.0, 30.0, true},
      // 25 us/row would read out longer than a 60 fps frame: the simulator refuses it.
      {"rolling 15 us/row 60 fps, time", true, 15000.0, 60.0, true},
  };
  for (const TimeCase& tc : cases) {
    double z_max = 0, z2 = 0, bias0_sq = 0, bias0_v = 0, scatter_v = 0, mean_v = 0, sd_sum = 0;
    int n = 0, nb = 0;
    std::string failure;  // The last failure, printed when no scene gave a result.
    for (int s = 0; s < args.time_seeds; ++s) {
      RoomSpec spec;
      spec.num_cameras = 5;
      spec.num_instants = args.time_instants;
      spec.instant_rate_hz = tc.rate_hz;
      spec.free_running = tc.free_running;
      spec.line_delay_ns = tc.line_delay_ns;
      spec.seed = args.first_seed + s;
      StatusOr<sim::SimulatedScene> scene = sim::SimulateScene(testing::SceneOptionsFor(spec));
      if (!scene.ok()) {
        failure = scene.status().ToString();
        continue;
      }
      NetworkCalibrationOptions options;
      options.bundle.num_threads = args.threads;
      options.init.num_threads = args.threads;
      ApplyMotionArgs(args, &options.bundle);
      // Per camera: the error of its offset against camera 0's in each run (run 0 noise-free),
      // and its reported variance (from the full covariance: runs may pick another reference).
      std::vector<std::vector<double>> err(spec.num_cameras), var(spec.num_cameras);
      for (int k = 0; k <= draws; ++k) {
        sim::ObservationOptions oo;
        oo.noise_sigma_px = k == 0 ? 0.0 : 0.3;
        oo.seed = spec.seed + 1000 + 7 * k;
        StatusOr<sim::SimulatedObservations> obs = sim::MakeObservations(*scene, oo);
        if (!obs.ok()) break;
        StatusOr<NetworkCalibrationResult> r = CalibrateNetwork(obs->dataset, options);
        if (!r.ok() || !r->problem.continuous_time || !r->has_covariance) {
          failure = !r.ok() ? r.status().ToString() : "no continuous time or no covariance";
          break;
        }
        testing::SimulatedRoom room{*scene, std::move(*obs)};
        const std::vector<double> truth = testing::TrueTimeOffsetsNs(room, 0);
        const NetworkCovariance& cov = r->covariance;
        auto index = [&](int c) { return cov.time_index[c][kParamTimeOffset]; };
        for (int c = 1; c < spec.num_cameras; ++c) {
          const double est =
              r->problem.cameras[c].time_offset_ns - r->problem.cameras[0].time_offset_ns;
          const int a = index(c), b = index(0);
          double v = 0.0;
          if (a >= 0) v += cov.covariance(a, a);
          if (b >= 0) v += cov.covariance(b, b);
          if (a >= 0 && b >= 0) v -= 2.0 * cov.covariance(a, b);
          err[c].push_back(est - truth[c]);
          var[c].push_back(v);
        }
      }
      for (int c = 0; c < spec.num_cameras; ++c) {
        if (c == 0 || static_cast<int>(err[c].size()) != draws + 1) continue;
        // Without noise draws, the noise-free run's reported variance.
        double mean = 0, rep = draws > 0 ? 0.0 : var[c][0], scatter = 0;
        for (int k = 1; k <= draws; ++k) {
          mean += err[c][k] / draws;
          rep += var[c][k] / draws;
          z2 += err[c][k] * err[c][k] / var[c][k];
          z_max = std::max(z_max, std::abs(err[c][k]) / std::sqrt(var[c][k]));
          ++n;
        }
        for (int k = 1; k <= draws && draws > 1; ++k) {
          scatter += std::pow(err[c][k] - mean, 2) / (draws - 1);
        }
        bias0_sq += err[c][0] * err[c][0];
        bias0_v += err[c][0] * err[c][0] / rep;
        scatter_v += scatter / rep;
        mean_v += mean * mean / rep;
        sd_sum += std::sqrt(rep);
        ++nb;
      }
    }
    if (nb == 0) {
      std::printf("%-32s failed: %s\n", tc.name, failure.c_str());
      continue;
    }
    std::printf("%-32s %7.2f %7.2f %9.1f %9.2f %9.2f %9.2f %8.1f\n", tc.name, z2 / n, z_max,
                1e-3 * std::sqrt(bias0_sq / nb), bias0_v / nb, scatter_v / nb, mean_v / nb,
                1e-3 * sd_sum / nb);
  }
}

// Solve time of 16 cameras x N instants at 60 fps with and without the continuous-time model.
void PrintTimeSpeed(const Args& args) {
  std::printf("\n== Continuous time, speed: 16 cameras, %d instants at 60 fps, 5 beads ==\n",
              args.time_speed_instants);
  std::printf("%-30s %9s %9s %9s %7s %6s %6s %6s\n", "case", "bundle s", "total s", "cov s",
              "rounds", "passes", "iters", "ratio");
  double reference_s = 0.0;
  for (const auto& [name, free_running, model] :
       {std::tuple<const char*, bool, bool>{"synchronized, sync model", false, false},
        {"synchronized, time model", false, true},
        {"free running, time model", true, true}}) {
    RoomSpec spec;
    spec.num_cameras = 16;
    spec.num_instants = args.time_speed_instants;
    spec.bead_distances_m = {0.2, 0.4, 0.6, 0.8, 1.0};
    spec.instant_rate_hz = 60.0;
    spec.free_running = free_running;
    spec.seed = 3;
    StatusOr<testing::SimulatedRoom> room = testing::SimulateRoom(spec);
    if (!room.ok()) continue;
    NetworkCalibrationOptions options;
    options.bundle.num_threads = args.threads;
    options.init.num_threads = args.threads;
    options.continuous_time = model;
    if (std::getenv("PLUMB_BENCH_DEBUG_SOLVE")) SetLogLevel(LogLevel::kDebug);
    const auto t0 = std::chrono::steady_clock::now();
    StatusOr<NetworkCalibrationResult> r = CalibrateNetwork(room->observations.dataset, options);
    SetLogLevel(LogLevel::kError);
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!r.ok()) {
      std::printf("%-30s failed: %s\n", name, r.status().ToString().c_str());
      continue;
    }
    if (reference_s == 0.0) reference_s = r->bundle_seconds;
    std::printf("%-30s %9.2f %9.2f %9.2f %7d %6d %6d %6.2f\n", name, r->bundle_seconds, total,
                r->covariance_seconds, r->bundle.time_rounds, r->bundle.passes,
                r->bundle.iterations, r->bundle_seconds / reference_s);
    if (args.verbose) std::printf("    %s\n", r->calibration.message.c_str());
  }
  std::printf("(ratio: bundle seconds over the synchronized model's on synchronized data)\n");
}

// A free wand (3 beads over 0.5 m, 0.3 px) in a room of cameras: errors of every camera's
// intrinsics and pose relative to camera 0 against the reported covariance (mean z^2; 1 when
// the covariance is right), the largest rotation and centre errors, and the time.
void PrintWand(const Args& args) {
  std::printf("\n== Free wand: %d cameras, %d instants, 3 beads over 0.5 m, 0.3 px ==\n",
              args.wand_cameras, args.wand_instants);
  std::printf("%5s %8s %8s %9s %9s %9s %9s %8s %8s %8s %8s\n", "seed", "instants", "z2 pose",
              "z2 all", "rot deg", "rot sd", "ctr mm", "ctr sd", "df/f %", "init s", "total s");
  for (int seed = args.first_seed; seed < args.first_seed + args.wand_seeds; ++seed) {
    StatusOr<sim::WandSimulation> wand = sim::SimulateWand(
        testing::WandRoom(args.wand_cameras, args.wand_instants, 0.3, static_cast<uint64_t>(seed)));
    if (!wand.ok()) {
      std::printf("%5d simulation failed: %s\n", seed, wand.status().ToString().c_str());
      continue;
    }
    NetworkCalibrationOptions options;
    options.bundle.num_threads = args.threads;
    options.init.num_threads = args.threads;
    const auto t0 = std::chrono::steady_clock::now();
    StatusOr<NetworkCalibrationResult> r = CalibrateNetwork(wand->dataset, options);
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!r.ok()) {
      std::printf("%5d failed: %s\n", seed, r.status().ToString().c_str());
      continue;
    }
    const int gauge = r->gauge_camera;
    const BundleProblem truth = testing::InGaugeFrame(testing::WandTruthCameras(*wand), gauge);
    const BundleProblem est = testing::InGaugeFrame(r->problem, gauge);
    double z2_pose = 0, z2_all = 0, rot_max = 0, rot_sd = 0, ctr_max = 0, ctr_sd = 0, df = 0;
    int n_pose = 0, n_all = 0;
    for (size_t c = 0; c < est.cameras.size(); ++c) {
      if (!est.cameras[c].active) continue;
      const auto e = testing::CameraErrors(est.cameras[c], truth.cameras[c]);
      for (int k = 0; k < kNumCameraParams; ++k) {
        const double sd = r->covariance.StdDev(static_cast<int>(c), k);
        if (!(sd > 0.0)) continue;
        z2_all += e[k] * e[k] / (sd * sd);
        ++n_all;
        if (k >= kParamRx) {
          z2_pose += e[k] * e[k] / (sd * sd);
          ++n_pose;
        }
      }
      df = std::max(df, 100.0 * std::abs(e[kParamFx]) / truth.cameras[c].intrinsics.fx);
      if (static_cast<int>(c) == gauge) continue;
      const Rigid3d& te = est.cameras[c].cam_from_world;
      const Rigid3d& tt = truth.cameras[c].cam_from_world;
      rot_max = std::max(
          rot_max, Eigen::AngleAxisd(te.rotation * tt.rotation.conjugate()).angle() / kDegToRad);
      ctr_max =
          std::max(ctr_max, 1e3 * (te.Inverse().translation - tt.Inverse().translation).norm());
      const Eigen::Matrix<double, 6, 6> pc = r->covariance.PoseCovariance(static_cast<int>(c));
      const Eigen::Matrix3d rt = tt.RotationMatrix().transpose();
      Eigen::Matrix<double, 3, 6> jc;
      jc << -rt * CrossProductMatrix(tt.translation), -rt;
      rot_sd = std::max(rot_sd, std::sqrt(pc.topLeftCorner<3, 3>().trace()) / kDegToRad);
      ctr_sd = std::max(ctr_sd, 1e3 * std::sqrt((jc * pc * jc.transpose()).trace()));
    }
    int instants = 0;
    for (char o : r->problem.ObservedInstants()) instants += o;
    std::printf("%5d %8d %8.2f %9.2f %9.4f %9.4f %9.2f %8.2f %8.3f %8.2f %8.2f\n", seed, instants,
                n_pose ? z2_pose / n_pose : std::nan(""), n_all ? z2_all / n_all : std::nan(""),
                rot_max, rot_sd, ctr_max, ctr_sd, df, r->init_seconds, total);
    if (args.verbose) std::printf("    %s\n", r->calibration.message.c_str());
  }
  std::printf(
      "(z2: mean squared error / reported sd over the pose parameters, and over all estimated "
      "parameters; rot, ctr: largest rotation and centre error relative to the gauge camera, "
      "and the largest reported sd (rms over the 3 axes); df/f: largest focal length error)\n");
}

// The wand start against others (issue 12): the bundle (SolveNetworkBundle, default options)
// from InitializeWandNetwork's start, from the truth, and from the truth perturbed by 5 % and
// 20 % (testing::PerturbedStart), on the wand room of --section wand. Per start: Ceres
// iterations, seconds, final rms, the final cost's difference from the truth start's, the
// largest camera-parameter distance from the truth start's minimum in reported sd (at the start
// and at the end), and the mean z^2 of the end against the truth.
void PrintWandStarts(const Args& args) {
  std::printf("\n== Wand starts: %d cameras, %d instants, 3 beads over 0.5 m, 0.3 px ==\n",
              args.wand_cameras, args.wand_instants);
  std::printf("%5s %-12s %6s %7s %8s %11s %6s %10s %10s %7s\n", "seed", "start", "iters", "s",
              "rms px", "dcost px2", "dinl", "start sd", "end sd", "z2");
  for (int seed = args.first_seed; seed < args.first_seed + args.wand_seeds; ++seed) {
    StatusOr<sim::WandSimulation> wand = sim::SimulateWand(
        testing::WandRoom(args.wand_cameras, args.wand_instants, 0.3, static_cast<uint64_t>(seed)));
    if (!wand.ok()) continue;
    WandInitOptions init_options;
    const auto t0 = std::chrono::steady_clock::now();
    auto init = InitializeWandNetwork(wand->dataset, init_options);
    const double init_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!init.ok()) {
      std::printf("%5d init failed: %s\n", seed, init.status().ToString().c_str());
      continue;
    }
    const int gauge = init->root;
    NetworkBundleOptions options;
    options.num_threads = args.threads;
    options.parameterization.gauge_camera = gauge;
    const BundleProblem truth_start = testing::WandTruthStart(*wand, init->problem, gauge);
    const std::vector<std::pair<std::string, BundleProblem>> starts = {
        {"truth", truth_start},
        {"wand_init", init->problem},
        {"truth+5%", testing::PerturbedStart(truth_start, gauge, 0.05, seed + 7)},
        {"truth+20%", testing::PerturbedStart(truth_start, gauge, 0.20, seed + 7)}};
    BundleProblem reference;
    double reference_cost = 0.0;
    int reference_inliers = 0;
    NetworkCovariance cov;
    for (const auto& [name, start] : starts) {
      BundleProblem p = start;
      for (BundleCamera& cam : p.cameras) cam.intrinsics.skew = 0.0;
      const auto t1 = std::chrono::steady_clock::now();
      StatusOr<NetworkBundleSummary> s = SolveNetworkBundle(options, &p);
      const double secs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
      if (!s.ok()) {
        std::printf("%5d %-12s failed: %s\n", seed, name.c_str(), s.status().ToString().c_str());
        continue;
      }
      if (name == "truth") {
        NetworkCovarianceOptions co;
        co.parameterization = options.parameterization;
        co.num_threads = args.threads;
        auto c = ComputeNetworkCovariance(p, co);
        if (!c.ok()) {
          std::printf("%5d covariance failed: %s\n", seed, c.status().ToString().c_str());
          break;
        }
        cov = *c;
        reference = p;
        reference_cost = s->final_cost;
        reference_inliers = s->num_inliers;
      }
      const testing::Z2Summary z = testing::WandZ2(truth_start, p, cov);
      std::printf("%5d %-12s %6d %7.2f %8.4f %11.2e %6d %10.1f %10.4f %7.2f\n", seed, name.c_str(),
                  s->iterations, secs + (name == "wand_init" ? init_s : 0.0), s->rms_px,
                  s->final_cost - reference_cost, s->num_inliers - reference_inliers,
                  testing::LargestDifferenceInSd(start, reference, cov),
                  testing::LargestDifferenceInSd(p, reference, cov), z.mean_z2);
    }
  }
  std::printf(
      "(s: bundle seconds, wand_init's with the init's; dcost: final cost minus the truth "
      "start's; dinl: inliers minus the truth start's; start sd / end sd: largest camera-parameter "
      "distance from the truth start's "
      "minimum in its reported sd; z2: mean squared error / sd against the truth)\n");
}

// A wand filmed by triggered and by free-running cameras (random phase over a frame period,
// +-8 ms stamp latencies), at 60 fps, solved with the synchronized and the continuous-time
// model: mean z^2 of the cameras against the reported sd, largest rotation / centre error
// relative to the gauge camera, focal error, largest offset error and mean (offset error / sd)^2.
void PrintWandTime(const Args& args) {
  std::printf(
      "\n== Wand in time: %d cameras, %d instants at 60 fps, 3 beads over 0.5 m, 0.3 px ==\n",
      args.wand_cameras, args.wand_time_instants);
  std::printf("%5s %-22s %8s %9s %8s %8s %10s %7s %7s %7s\n", "seed", "case", "z2 all", "rot deg",
              "ctr mm", "df/f %", "dt err us", "dt z2", "rounds", "s");
  for (int seed = args.first_seed; seed < args.first_seed + args.wand_seeds; ++seed) {
    for (const bool free_running : {false, true}) {
      RoomSpec spec;
      spec.wand = true;
      spec.num_cameras = args.wand_cameras;
      spec.num_instants = args.wand_time_instants;
      spec.instant_rate_hz = 60.0;
      spec.free_running = free_running;
      spec.seed = static_cast<uint64_t>(seed);
      StatusOr<testing::SimulatedRoom> room = testing::SimulateRoom(spec);
      if (!room.ok()) continue;
      for (const bool continuous : {false, true}) {
        NetworkCalibrationOptions options;
        options.bundle.num_threads = args.threads;
        options.init.num_threads = args.threads;
        options.continuous_time = continuous;
        ApplyMotionArgs(args, &options.bundle);
        const std::string name = std::string(free_running ? "free data, " : "sync data, ") +
                                 (continuous ? "time model" : "sync model");
        const auto t0 = std::chrono::steady_clock::now();
        StatusOr<NetworkCalibrationResult> r =
            CalibrateNetwork(room->observations.dataset, options);
        const double secs =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!r.ok()) {
          std::printf("%5d %-22s failed: %s\n", seed, name.c_str(), r.status().ToString().c_str());
          continue;
        }
        const int gauge = r->gauge_camera;
        const BundleProblem truth = testing::InGaugeFrame(testing::TruthProblem(*room), gauge);
        const BundleProblem est = testing::InGaugeFrame(r->problem, gauge);
        const testing::Z2Summary z = testing::WandZ2(truth, est, r->covariance);
        double rot = 0.0, ctr = 0.0, df = 0.0, dt_max = 0.0, dt_z2 = 0.0;
        int dt_n = 0;
        const std::vector<double> offsets =
            testing::TrueTimeOffsetsNs(*room, std::max(0, r->problem.time_reference_camera));
        for (size_t c = 0; c < est.cameras.size(); ++c) {
          const Rigid3d& te = est.cameras[c].cam_from_world;
          const Rigid3d& tt = truth.cameras[c].cam_from_world;
          rot = std::max(
              rot, Eigen::AngleAxisd(te.rotation * tt.rotation.conjugate()).angle() / kDegToRad);
          ctr = std::max(ctr, 1e3 * (te.Inverse().translation - tt.Inverse().translation).norm());
          df = std::max(
              df, 100.0 * std::abs(est.cameras[c].intrinsics.fx - truth.cameras[c].intrinsics.fx) /
                      truth.cameras[c].intrinsics.fx);
          const CameraCalibration& cc = r->calibration.cameras[c];
          if (!r->problem.continuous_time || !(cc.time_offset_stddev_ns > 0.0)) continue;
          const double e = cc.time_offset_ns - offsets[c];
          dt_max = std::max(dt_max, std::abs(e) * 1e-3);
          dt_z2 += (e / cc.time_offset_stddev_ns) * (e / cc.time_offset_stddev_ns);
          ++dt_n;
        }
        std::printf("%5d %-22s %8.2f %9.4f %8.2f %8.3f %10.1f %7.2f %7d %7.2f\n", seed,
                    name.c_str(), z.mean_z2, rot, ctr, df, dt_n ? dt_max : std::nan(""),
                    dt_n ? dt_z2 / dt_n : std::nan(""), r->bundle.time_rounds, secs);
        if (args.verbose) std::printf("    %s\n", r->calibration.message.c_str());
      }
    }
  }
  std::printf("(dt: the offsets of the continuous-time model against the true ones)\n");
}
}  // namespace
}  // namespace plumb

int main(int argc, char** argv) {
  plumb::Args args;
  // The integer flags, each with its value.
  const std::map<std::string, int*> int_flags = {
      {"--seeds", &args.seeds},
      {"--instants", &args.instants},
      {"--speed-instants", &args.speed_instants},
      {"--threads", &args.threads},
      {"--init-instants", &args.init_instants},
      {"--first-seed", &args.first_seed},
      {"--config", &args.only_config},
      {"--time-seeds", &args.time_seeds},
      {"--time-instants", &args.time_instants},
      {"--time-speed-instants", &args.time_speed_instants},
      {"--wand-seeds", &args.wand_seeds},
      {"--wand-instants", &args.wand_instants},
      {"--wand-cameras", &args.wand_cameras},
      {"--wand-time-instants", &args.wand_time_instants},
      {"--motion-window", &args.motion_window},
      {"--motion-degree", &args.motion_degree},
      {"--z2-draws", &args.z2_draws}};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* { return i + 1 < argc ? argv[++i] : ""; };
    if (auto flag = int_flags.find(a); flag != int_flags.end()) {
      *flag->second = std::atoi(next());
    } else if (a == "--init-tolerance") {
      args.init_tolerance = std::atof(next());
    } else if (a == "--linear-solver") {
      args.linear_solver = next();
    } else if (a == "--speed-single") {
      args.speed_single = true;
    } else if (a == "--verbose") {
      args.verbose = true;
    } else if (a == "--section") {
      args.section = next();
    } else {
      std::fprintf(
          stderr,
          "usage: %s [--seeds S] [--first-seed S0] [--instants N] [--speed-instants N] "
          "[--threads T] [--section accuracy|speed|all] [--config 0-3] [--verbose] "
          "[--speed-single] [--linear-solver sparse|dense|iterative] "
          "[--section time|time-speed|time-z2] "
          "[--time-seeds S] [--time-instants N] [--time-speed-instants N] [--section wand] "
          "[--wand-seeds S] [--wand-instants N] [--wand-cameras C] [--section wand-start] "
          "[--section wand-time] [--wand-time-instants N] [--motion-window W] [--motion-degree "
          "2|3] "
          "[--z2-draws D]\n",
          argv[0]);
      return 2;
    }
  }
  if (args.seeds < 1 || args.instants < 10 || args.speed_instants < 10 || args.wand_seeds < 1 ||
      args.wand_instants < 10 || args.wand_cameras < 2) {
    std::fprintf(stderr, "bad arguments\n");
    return 2;
  }
  plumb::SetLogLevel(plumb::LogLevel::kError);
  if (args.section == "speed" || args.section == "all") plumb::PrintSpeed(args);
  if (args.section == "accuracy" || args.section == "all") plumb::PrintAccuracy(args);
  if (args.section == "time" || args.section == "all") plumb::PrintTime(args);
  if (args.section == "time-speed" || args.section == "all") plumb::PrintTimeSpeed(args);
  if (args.section == "time-z2") plumb::PrintTimeZ2(args);
  if (args.section == "wand" || args.section == "all") plumb::PrintWand(args);
  if (args.section == "wand-start" || args.section == "all") plumb::PrintWandStarts(args);
  if (args.section == "wand-time" || args.section == "all") plumb::PrintWandTime(args);
  return 0;
}
