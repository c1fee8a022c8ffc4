// SPDX-License-Identifier: Apache-2.0
// Benchmark of the network calibration (CalibrateNetwork, the multi-camera `plumb solve`),
// printing tables: accuracy against the Cramér-Rao bound on simulated 8-camera rooms (one and
// four hangings, with and without 2 % outliers), reported standard deviations against the
// empirical spread over seeds, bead spacing from free triangulation, and speed and memory of
// 16 cameras x N instants x 5 beads for N, 2N, 4N.
//
// usage: network_bundle_benchmark [--seeds S] [--instants N] [--speed-instants N]
//                                 [--section accuracy|speed|all] [--threads T]
#include <sys/resource.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "solver/logging.h"
#include "solver/network_calibrate.h"
#include "solver/network_covariance.h"
#include "solver/network_test_util.h"

namespace plumb {
namespace {

using testing::RoomSpec;

struct Args {
  int seeds = 20;
  int instants = 1500;
  int speed_instants = 750;  // N of t(N), t(2N), t(4N).
  int threads = 0;
  std::string section = "all";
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

void RunConfig(const Args& args, int hangings, double outliers, ConfigResult* out) {
  for (int s = 0; s < args.seeds; ++s) {
    RoomSpec spec;
    spec.num_cameras = 8;
    spec.num_instants = args.instants;
    spec.num_hangings = hangings;
    spec.noise_px = 0.3;
    spec.outlier_fraction = outliers;
    spec.seed = 100 + s;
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
    StatusOr<NetworkCalibrationResult> r = CalibrateNetwork(room->observations.dataset, options);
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
      if (r->quality.has_suggestion) out->weak_example += " | " + r->quality.suggestion;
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
  std::printf("%8s %10s %9s %9s %9s %9s %9s %9s %8s\n", "instants", "beads", "init s", "bundle s",
              "cov s", "quality s", "total s", "s/1000i", "peakMB");
  for (int factor : {1, 2, 4}) {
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
    const auto t0 = std::chrono::steady_clock::now();
    StatusOr<NetworkCalibrationResult> r = CalibrateNetwork(room->observations.dataset, options);
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!r.ok()) {
      std::printf("%8d failed: %s\n", spec.num_instants, r.status().ToString().c_str());
      continue;
    }
    std::printf("%8d %10zu %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %8.0f\n", spec.num_instants,
                room->observations.dataset.points.size(), r->init_seconds, r->bundle_seconds,
                r->covariance_seconds, r->quality_seconds, total,
                1000.0 * total / spec.num_instants, PeakRssMb());
  }
  std::printf("(peakMB: the process' peak resident set so far, simulation included)\n");
}

}  // namespace
}  // namespace plumb

int main(int argc, char** argv) {
  plumb::Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--seeds") {
      args.seeds = std::atoi(next());
    } else if (a == "--instants") {
      args.instants = std::atoi(next());
    } else if (a == "--speed-instants") {
      args.speed_instants = std::atoi(next());
    } else if (a == "--threads") {
      args.threads = std::atoi(next());
    } else if (a == "--section") {
      args.section = next();
    } else {
      std::fprintf(stderr,
                   "usage: %s [--seeds S] [--instants N] [--speed-instants N] [--threads T] "
                   "[--section accuracy|speed|all]\n",
                   argv[0]);
      return 2;
    }
  }
  if (args.seeds < 1 || args.instants < 10 || args.speed_instants < 10) {
    std::fprintf(stderr, "bad arguments\n");
    return 2;
  }
  plumb::SetLogLevel(plumb::LogLevel::kError);
  if (args.section == "speed" || args.section == "all") plumb::PrintSpeed(args);
  if (args.section == "accuracy" || args.section == "all") plumb::PrintAccuracy(args);
  return 0;
}
