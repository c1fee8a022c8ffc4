// SPDX-License-Identifier: Apache-2.0
// The network bundle adjustment: Ceres problem construction, the robust pass and the outlier
// rejection loop.
#include "solver/network/network_bundle.h"

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/product_manifold.h>
#include <ceres/sphere_manifold.h>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>
#include <sstream>
#include <unordered_map>

#include "solver/logging.h"
#include "solver/math/geometry.h"
#include "solver/math/parallel.h"
#include "solver/math/statistics.h"
#include "solver/network/network_bead_cost.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "solver.network";

// Median of |r| of a 2D Gaussian with unit variance per coordinate: sqrt(2 ln 2).
constexpr double kRayleighMedian = 1.1774100225154747;

// Contiguous parameter blocks for Ceres, copied from and back into a BundleProblem.
struct ParameterBlocks {
  std::vector<std::array<double, kCameraBlockSize>> camera;
  std::vector<std::array<double, 3>> fixed_point, direction;
  // Free wand instants: the origin then the direction (their `direction` entry is unused).
  std::vector<std::array<double, 6>> wand;
  // Continuous-time model: per camera [offset ms, line delay us/row]; per instant its motion
  // (kMotionSize numbers, NetworkTimedViewCost: data the costs read, not parameters).
  std::vector<std::array<double, kTimeBlockSize>> time;
  std::vector<std::array<double, kMotionSize>> motion;

  explicit ParameterBlocks(const BundleProblem& p) {
    const size_t nc = p.cameras.size();
    camera.resize(nc);
    for (size_t c = 0; c < nc; ++c) {
      const BundleCamera& cam = p.cameras[c];
      const auto intr = cam.intrinsics.IntrinsicParams();
      std::copy(intr.begin(), intr.end(), camera[c].begin() + kCameraBlockIntrinsics);
      std::copy(cam.intrinsics.dist.begin(), cam.intrinsics.dist.end(),
                camera[c].begin() + kCameraBlockDistortion);
      const Eigen::Quaterniond q = cam.cam_from_world.rotation.normalized();
      const double qa[4] = {q.x(), q.y(), q.z(), q.w()};
      std::copy(qa, qa + 4, camera[c].begin() + kCameraBlockRotation);
      for (int k = 0; k < 3; ++k) {
        camera[c][kCameraBlockTranslation + k] = cam.cam_from_world.translation[k];
      }
    }
    fixed_point.resize(p.fixed_points.size());
    for (size_t h = 0; h < p.fixed_points.size(); ++h) {
      for (int k = 0; k < 3; ++k) fixed_point[h][k] = p.fixed_points[h][k];
    }
    direction.resize(p.instants.size());
    wand.resize(p.AnyFree() ? p.instants.size() : 0);
    LoadDirections(p);
    time.resize(nc);
    for (size_t c = 0; c < nc; ++c) {
      time[c] = {p.cameras[c].time_offset_ns * 1e-9 / kTimeOffsetUnitS,
                 p.cameras[c].line_delay_ns * 1e-9 / kLineDelayUnitS};
    }
    motion.resize(p.instants.size());
    LoadMotion(p);
  }

  void LoadMotion(const BundleProblem& p) {
    for (size_t i = 0; i < p.instants.size(); ++i) motion[i] = p.instants[i].Motion();
  }

  // The directions (and the wand instants' origins) of `p`.
  void LoadDirections(const BundleProblem& p) {
    for (size_t i = 0; i < p.instants.size(); ++i) {
      const Eigen::Vector3d n = p.instants[i].direction.normalized();
      for (int k = 0; k < 3; ++k) direction[i][k] = n[k];
      if (!p.InstantIsFree(static_cast<int>(i))) continue;
      for (int k = 0; k < 3; ++k) {
        wand[i][k] = p.instants[i].origin[k];
        wand[i][3 + k] = n[k];
      }
    }
  }

  void CopyTo(BundleProblem* p) const {
    for (size_t c = 0; c < p->cameras.size(); ++c) {
      BundleCamera& cam = p->cameras[c];
      const double* b = camera[c].data();
      cam.intrinsics.SetIntrinsicParams(b + kCameraBlockIntrinsics);
      std::copy(b + kCameraBlockDistortion, b + kCameraBlockDistortion + 5,
                cam.intrinsics.dist.begin());
      const double* q = b + kCameraBlockRotation;
      cam.cam_from_world.rotation = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized();
      const double* t = b + kCameraBlockTranslation;
      cam.cam_from_world.translation = Eigen::Vector3d(t[0], t[1], t[2]);
      cam.time_offset_ns = time[c][0] * kTimeOffsetUnitS * 1e9;
      cam.line_delay_ns = time[c][1] * kLineDelayUnitS * 1e9;
    }
    for (size_t h = 0; h < p->fixed_points.size(); ++h) {
      p->fixed_points[h] = Eigen::Vector3d(fixed_point[h][0], fixed_point[h][1], fixed_point[h][2]);
    }
    for (size_t i = 0; i < p->instants.size(); ++i) {
      BundleInstant& in = p->instants[i];
      if (p->InstantIsFree(static_cast<int>(i))) {
        in.origin = Eigen::Vector3d(wand[i][0], wand[i][1], wand[i][2]);
        in.direction = Eigen::Vector3d(wand[i][3], wand[i][4], wand[i][5]).normalized();
      } else {
        in.direction =
            Eigen::Vector3d(direction[i][0], direction[i][1], direction[i][2]).normalized();
      }
    }
  }
};

class ProgressCallback : public ceres::IterationCallback {
 public:
  ProgressCallback(const std::function<void(const std::string&)>& progress, const int* pass,
                   const std::string* what, const int* num_beads)
      : progress_(progress), pass_(pass), what_(what), num_beads_(num_beads) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    std::ostringstream os;
    os << "bundle pass " << *pass_ << " (" << *what_ << "): iteration " << s.iteration << ", cost "
       << s.cost << ", rms " << std::sqrt(2.0 * s.cost / std::max(1, *num_beads_)) << " px";
    progress_(os.str());
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const std::function<void(const std::string&)>& progress_;
  const int* pass_;
  const std::string* what_;
  const int* num_beads_;
};

struct PassResult {
  bool usable = false;  // Ceres produced a solution (converged or ran out of iterations).
  bool converged = false;
  int iterations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  std::string report;
};

// Which parameter blocks a set of observations touches.
struct BlockUsage {
  std::vector<char> camera, hanging, instant;  // instant: 1 = used, 2 = used, a free wand.
  std::vector<int> time_free;  // Estimated time parameters per camera (continuous time).

  explicit BlockUsage(const BundleProblem& p)
      : camera(p.cameras.size(), 0),
        hanging(p.fixed_points.size(), 0),
        instant(p.instants.size(), 0),
        time_free(p.cameras.size(), 0) {
    if (!p.continuous_time) return;
    for (size_t c = 0; c < p.cameras.size(); ++c) {
      time_free[c] =
          (p.cameras[c].estimate_time_offset ? 1 : 0) + (p.cameras[c].estimate_line_delay ? 1 : 0);
    }
  }
  void Add(const BundleProblem& p, const BundleObservation& o) {
    camera[o.camera] = 1;
    if (p.InstantIsFree(o.instant)) {
      instant[o.instant] = 2;
    } else {
      instant[o.instant] = 1;
      hanging[p.instants[o.instant].hanging] = 1;
    }
  }
  // Free parameters of the reduced camera system: the cameras' (the gauge's pose held fixed) and
  // the fixed points'.
  int ReducedSize(const BundleParameterization& par) const {
    int n = 0;
    for (size_t c = 0; c < camera.size(); ++c) {
      if (camera[c]) {
        n += par.NumFreeCameraParams() + (static_cast<int>(c) == par.gauge_camera ? 0 : 6) +
             time_free[c];
      }
    }
    for (char h : hanging) n += h ? 3 : 0;
    return n;
  }
  // Every free parameter: those of the reduced system, 2 per direction and 5 per wand instant.
  int NumParameters(const BundleParameterization& par) const {
    int n = ReducedSize(par);
    for (char i : instant) n += i == 2 ? 5 : i ? 2 : 0;
    return n;
  }
};

// The Ceres problem of the bundle, built once: one residual block per view (camera, instant)
// holding that view's beads. Passes change the loss (through a LossFunctionWrapper) and switch
// beads on and off (outliers) without rebuilding it. Building it has three stages: the residual
// blocks (AddViews), the manifolds and the elimination order of the parameter blocks they touch
// (SetManifolds), and the solver settings (ConfigureSolver).
class CeresBundle {
 public:
  CeresBundle(const NetworkBundleOptions& options, const BundleProblem& problem,
              const std::vector<int>& used, ParameterBlocks* blocks) {
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres_ = std::make_unique<ceres::Problem>(problem_options);
    loss_ = std::make_unique<ceres::LossFunctionWrapper>(nullptr, ceres::TAKE_OWNERSHIP);
    const BlockUsage usage = AddViews(problem, used, blocks);
    SetManifolds(options.parameterization, usage, blocks);
    if (problem.continuous_time) SetTimeManifolds(problem, usage, blocks);
    ConfigureSolver(options, usage.ReducedSize(options.parameterization));
  }

  // Switches every bead on or off from BundleObservation::inlier.
  void SyncEnabled(const BundleProblem& problem) {
    num_enabled_ = 0;
    for (View& v : views_) {
      for (size_t k = 0; k < v.members.size(); ++k) {
        const bool in = problem.observations[v.members[k]].inlier;
        if (v.cost != nullptr) v.cost->SetEnabled(static_cast<int>(k), in);
        if (v.timed != nullptr) v.timed->SetEnabled(static_cast<int>(k), in);
        num_enabled_ += in ? 1 : 0;
      }
    }
  }

  // `loss` nullptr = least squares; the wrapper takes ownership.
  PassResult Solve(ceres::LossFunction* loss, double function_tolerance, int pass,
                   const std::string& what) {
    loss_->Reset(loss, ceres::TAKE_OWNERSHIP);
    solver_options_.function_tolerance = function_tolerance;
    pass_ = pass;
    what_ = what;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options_, ceres_.get(), &summary);
    PLUMB_LOG(kDebug, kLogCategory) << summary.FullReport();
    PassResult result;
    result.usable = summary.termination_type == ceres::CONVERGENCE ||
                    summary.termination_type == ceres::NO_CONVERGENCE ||
                    summary.termination_type == ceres::USER_SUCCESS;
    result.converged = summary.termination_type == ceres::CONVERGENCE;
    result.iterations = static_cast<int>(summary.iterations.size());
    result.initial_cost = summary.initial_cost;
    result.final_cost = summary.final_cost;
    result.report = summary.message;
    return result;
  }

 private:
  using CameraManifold =
      ceres::ProductManifold<ceres::SubsetManifold, ceres::SubsetManifold,
                             ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>;
  using GaugeManifold =
      ceres::ProductManifold<ceres::SubsetManifold, ceres::SubsetManifold, ceres::SubsetManifold>;
  struct View {
    NetworkViewCost* cost;        // Owned by ceres_; nullptr under the continuous-time model.
    NetworkTimedViewCost* timed;  // Owned by ceres_; the continuous-time model's cost.
    std::vector<int> members;
  };

  // The residual blocks: the used observations grouped into views, instant-major, one
  // NetworkViewCost per view on (camera, fixed point of its hanging, direction of its instant).
  BlockUsage AddViews(const BundleProblem& problem, const std::vector<int>& used,
                      ParameterBlocks* blocks) {
    std::vector<int> order = used;
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      const BundleObservation& oa = problem.observations[a];
      const BundleObservation& ob = problem.observations[b];
      return std::make_pair(oa.instant, oa.camera) < std::make_pair(ob.instant, ob.camera);
    });
    BlockUsage usage(problem);
    for (size_t s = 0; s < order.size();) {
      const BundleObservation& first = problem.observations[order[s]];
      size_t e = s;
      std::vector<int> members;
      while (e < order.size() && problem.observations[order[e]].instant == first.instant &&
             problem.observations[order[e]].camera == first.camera) {
        members.push_back(order[e]);
        ++e;
      }
      const int c = first.camera, i = first.instant, h = problem.instants[i].hanging;
      if (problem.continuous_time) {
        std::vector<NetworkTimedViewCost::Bead> beads;
        beads.reserve(members.size());
        const int64_t reference = problem.instants[i].reference_time_ns;
        for (int j : members) {
          const BundleObservation& o = problem.observations[j];
          const bool timed = o.time_ns >= 0 && reference >= 0;
          beads.push_back({problem.bead_distances_m[o.bead], o.uv,
                           timed ? static_cast<double>(o.time_ns - reference) * 1e-9 : 0.0, timed,
                           o.inlier});
        }
        const bool free_wand = problem.InstantIsFree(i);
        auto* cost =
            new NetworkTimedViewCost(std::move(beads), blocks->motion[i].data(), free_wand);
        if (free_wand) {
          ceres_->AddResidualBlock(cost, loss_.get(), blocks->camera[c].data(),
                                   blocks->wand[i].data(), blocks->time[c].data());
        } else {
          ceres_->AddResidualBlock(cost, loss_.get(), blocks->camera[c].data(),
                                   blocks->fixed_point[h].data(), blocks->direction[i].data(),
                                   blocks->time[c].data());
        }
        views_.push_back({nullptr, cost, std::move(members)});
      } else {
        std::vector<NetworkViewCost::Bead> beads;
        beads.reserve(members.size());  // Exactly: a room's views add up (16 x 3000: 7 MB).
        for (int j : members) {
          const BundleObservation& o = problem.observations[j];
          beads.push_back({problem.bead_distances_m[o.bead], o.uv, o.inlier});
        }
        const bool free_wand = problem.InstantIsFree(i);
        auto* cost = new NetworkViewCost(std::move(beads), free_wand);
        if (free_wand) {
          ceres_->AddResidualBlock(cost, loss_.get(), blocks->camera[c].data(),
                                   blocks->wand[i].data());
        } else {
          ceres_->AddResidualBlock(cost, loss_.get(), blocks->camera[c].data(),
                                   blocks->fixed_point[h].data(), blocks->direction[i].data());
        }
        views_.push_back({cost, nullptr, std::move(members)});
      }
      usage.Add(problem, first);
      s = e;
    }
    return usage;
  }

  // Manifolds of the used blocks (subsets of the intrinsics and distortion, quaternion, sphere;
  // the gauge camera's pose held) and the Schur elimination order: directions first (group 0),
  // then cameras and fixed points.
  void SetManifolds(const BundleParameterization& par, const BlockUsage& usage,
                    ParameterBlocks* blocks) {
    std::vector<int> fixed_intrinsics, fixed_distortion;
    if (!par.estimate_intrinsics) fixed_intrinsics = {kFx, kFy, kCx, kCy};
    if (!par.estimate_skew) fixed_intrinsics.push_back(kSkew);
    for (int k = 0; k < 5; ++k) {
      if (!par.estimate_distortion[k]) fixed_distortion.push_back(k);
    }
    camera_manifold_ = std::make_unique<CameraManifold>(
        ceres::SubsetManifold(5, fixed_intrinsics), ceres::SubsetManifold(5, fixed_distortion),
        ceres::EigenQuaternionManifold(), ceres::EuclideanManifold<3>());
    gauge_manifold_ = std::make_unique<GaugeManifold>(
        ceres::SubsetManifold(5, fixed_intrinsics), ceres::SubsetManifold(5, fixed_distortion),
        ceres::SubsetManifold(7, {0, 1, 2, 3, 4, 5, 6}));
    const bool all_intrinsics_fixed = fixed_intrinsics.size() + fixed_distortion.size() == 10;

    ordering_ = std::make_shared<ceres::ParameterBlockOrdering>();
    for (size_t c = 0; c < usage.camera.size(); ++c) {
      if (!usage.camera[c]) continue;
      double* block = blocks->camera[c].data();
      if (static_cast<int>(c) == par.gauge_camera) {
        if (all_intrinsics_fixed) {
          ceres_->SetParameterBlockConstant(block);
        } else {
          ceres_->SetManifold(block, gauge_manifold_.get());
        }
      } else {
        ceres_->SetManifold(block, camera_manifold_.get());
      }
      ordering_->AddElementToGroup(block, 1);
    }
    for (size_t h = 0; h < usage.hanging.size(); ++h) {
      if (usage.hanging[h]) ordering_->AddElementToGroup(blocks->fixed_point[h].data(), 1);
    }
    for (size_t i = 0; i < usage.instant.size(); ++i) {
      if (usage.instant[i] == 2) {
        ceres_->SetManifold(blocks->wand[i].data(), &wand_manifold_);
        ordering_->AddElementToGroup(blocks->wand[i].data(), 0);
      } else if (usage.instant[i]) {
        ceres_->SetManifold(blocks->direction[i].data(), &sphere_manifold_);
        ordering_->AddElementToGroup(blocks->direction[i].data(), 0);
      }
    }
  }

  // The time blocks of the used cameras: a subset manifold holding what is not estimated (the
  // whole block constant when nothing is), in the cameras' elimination group.
  void SetTimeManifolds(const BundleProblem& problem, const BlockUsage& usage,
                        ParameterBlocks* blocks) {
    for (size_t c = 0; c < usage.camera.size(); ++c) {
      if (!usage.camera[c]) continue;
      double* block = blocks->time[c].data();
      std::vector<int> held;
      if (!problem.cameras[c].estimate_time_offset) held.push_back(0);
      if (!problem.cameras[c].estimate_line_delay) held.push_back(1);
      if (held.size() == kTimeBlockSize) {
        ceres_->SetParameterBlockConstant(block);
      } else if (!held.empty()) {
        time_manifolds_.push_back(std::make_unique<ceres::SubsetManifold>(kTimeBlockSize, held));
        ceres_->SetManifold(block, time_manifolds_.back().get());
      }
      ordering_->AddElementToGroup(block, 1);
    }
  }

  // Levenberg-Marquardt with the linear solver of the options (kAuto: dense Schur up to
  // kMaxDenseSchurSize parameters of the reduced camera system, sparse beyond).
  void ConfigureSolver(const NetworkBundleOptions& options, int reduced_size) {
    solver_options_.minimizer_type = ceres::TRUST_REGION;
    solver_options_.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    BundleLinearSolver linear_solver = options.linear_solver;
    if (linear_solver == BundleLinearSolver::kAuto) {
      linear_solver = reduced_size <= kMaxDenseSchurSize ? BundleLinearSolver::kDenseSchur
                                                         : BundleLinearSolver::kSparseSchur;
    }
    switch (linear_solver) {
      case BundleLinearSolver::kAuto:
      case BundleLinearSolver::kSparseSchur:
        solver_options_.linear_solver_type = ceres::SPARSE_SCHUR;
        break;
      case BundleLinearSolver::kDenseSchur:
        solver_options_.linear_solver_type = ceres::DENSE_SCHUR;
        break;
      case BundleLinearSolver::kIterativeSchur:
        solver_options_.linear_solver_type = ceres::ITERATIVE_SCHUR;
        solver_options_.preconditioner_type = ceres::SCHUR_JACOBI;
        break;
    }
    solver_options_.linear_solver_ordering = ordering_;
    // Start close to Gauss-Newton: the initial values are good, and the default damping would
    // crawl along the weakly determined directions (condition numbers ~1e6 are normal here).
    solver_options_.initial_trust_region_radius = options.initial_trust_region_radius;
    solver_options_.max_num_iterations = options.max_iterations;
    solver_options_.function_tolerance = options.function_tolerance;
    solver_options_.gradient_tolerance = options.gradient_tolerance;
    solver_options_.parameter_tolerance = options.parameter_tolerance;
    solver_options_.num_threads = ResolveNumThreads(options.num_threads);
    solver_options_.logging_type = ceres::SILENT;
    solver_options_.minimizer_progress_to_stdout = false;
    if (options.progress) {
      callback_ =
          std::make_unique<ProgressCallback>(options.progress, &pass_, &what_, &num_enabled_);
      solver_options_.callbacks.push_back(callback_.get());
    }
  }

  std::unique_ptr<CameraManifold> camera_manifold_;
  std::unique_ptr<GaugeManifold> gauge_manifold_;
  ceres::SphereManifold<3> sphere_manifold_;
  ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::SphereManifold<3>> wand_manifold_;
  std::vector<std::unique_ptr<ceres::SubsetManifold>> time_manifolds_;
  std::unique_ptr<ceres::LossFunctionWrapper> loss_;
  std::unique_ptr<ceres::Problem> ceres_;  // Destroyed before the manifolds and the loss.
  std::vector<View> views_;
  std::shared_ptr<ceres::ParameterBlockOrdering> ordering_;
  ceres::Solver::Options solver_options_;
  std::unique_ptr<ProgressCallback> callback_;
  int pass_ = 0;
  std::string what_;
  int num_enabled_ = 0;
};

// Gauss-Newton (Huber-weighted, `huber_px`) on the direction of every instant marked in `which`
// (and a free wand instant's origin), the cameras and fixed points held fixed: the instants the
// robust pass left out, given the cameras it found; under the continuous-time model each bead is
// taken at its observation's time (the motion and the time parameters held). Runs on `threads`
// threads.
void RefineDirections(const std::vector<char>& which, double huber_px, int iterations, int threads,
                      BundleProblem* problem) {
  const int ni = static_cast<int>(problem->instants.size());
  std::vector<std::vector<int>> by_instant(ni);
  for (size_t j = 0; j < problem->observations.size(); ++j) {
    const BundleObservation& o = problem->observations[j];
    if (which[o.instant] && o.inlier && problem->cameras[o.camera].active) {
      by_instant[o.instant].push_back(static_cast<int>(j));
    }
  }
  std::vector<Eigen::Matrix3d> rotations(problem->cameras.size());
  for (size_t c = 0; c < problem->cameras.size(); ++c) {
    rotations[c] = problem->cameras[c].cam_from_world.RotationMatrix();
  }
  std::vector<std::array<double, kMotionSize>> motion(ni);
  for (int i = 0; i < ni && problem->continuous_time; ++i) {
    motion[i] = problem->instants[i].Motion();
  }
  auto work = [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      if (by_instant[i].empty()) continue;
      BundleInstant& in = problem->instants[i];
      const bool free_wand = problem->IsFree(in.hanging);
      // Unknowns: the direction's tangent (2), then for a wand the origin (3).
      const int nu = free_wand ? 5 : 2;
      for (int it = 0; it < iterations; ++it) {
        const Eigen::Vector3d n = in.direction;
        Eigen::Vector3d b1, b2;
        TangentBasis(n, &b1, &b2);
        Eigen::Matrix<double, 3, 2> tangent;
        tangent << b1, b2;
        Eigen::Matrix<double, 5, 5> h = Eigen::Matrix<double, 5, 5>::Zero();
        Eigen::Matrix<double, 5, 1> g = Eigen::Matrix<double, 5, 1>::Zero();
        for (int j : by_instant[i]) {
          const BundleObservation& o = problem->observations[j];
          const BundleCamera& cam = problem->cameras[o.camera];
          const double d = problem->bead_distances_m[o.bead];
          // Continuous time: the direction (and a wand's origin) at the observation's time (the
          // instant's motion and the camera's offset held), else the instant's.
          Eigen::Matrix3d d_dir = Eigen::Matrix3d::Identity();
          const Eigen::Vector3d seen =
              problem->continuous_time
                  ? MovedDirection(n, motion[i].data(), problem->ObservationDelay(o), &d_dir,
                                   nullptr)
                  : n;
          const Eigen::Vector3d x = rotations[o.camera] * (problem->OriginAt(o) + d * seen) +
                                    cam.cam_from_world.translation;
          const auto intr = cam.intrinsics.IntrinsicParams();
          double pixel[2];
          Eigen::Matrix<double, 2, 3, Eigen::RowMajor> d_point;
          if (!ProjectWithJacobians(intr.data(), cam.intrinsics.dist.data(), x.data(), pixel,
                                    nullptr, nullptr, &d_point)) {
            continue;
          }
          const Eigen::Vector2d r(pixel[0] - o.uv.x(), pixel[1] - o.uv.y());
          const Eigen::Matrix<double, 2, 3> d_bead = d_point * rotations[o.camera];
          Eigen::Matrix<double, 2, 5> jac = Eigen::Matrix<double, 2, 5>::Zero();
          jac.leftCols<2>() = d * d_bead * d_dir * tangent;
          if (free_wand) jac.rightCols<3>() = d_bead;
          const double e = r.norm();
          const double w = e <= huber_px ? 1.0 : huber_px / e;
          h += w * jac.transpose() * jac;
          g += w * jac.transpose() * r;
        }
        const Eigen::VectorXd step = -h.topLeftCorner(nu, nu).ldlt().solve(g.head(nu));
        if (!step.allFinite()) break;
        in.direction = (n + tangent * step.head<2>()).normalized();
        if (free_wand) in.origin += step.tail<3>();
        if (step.norm() < 1e-10) break;
      }
    }
  };
  ParallelForChunks(ni, NumChunks(ni, threads, 256),
                    [&](int, int begin, int end) { work(begin, end); });
}

// Observations that take part: those of active cameras, all marked inliers; the others are
// marked outliers.
std::vector<int> UsedObservations(BundleProblem* problem) {
  std::vector<int> used;
  for (size_t j = 0; j < problem->observations.size(); ++j) {
    BundleObservation& o = problem->observations[j];
    o.inlier = problem->cameras[o.camera].active;
    if (o.inlier) used.push_back(static_cast<int>(j));
  }
  return used;
}

// The regular subsample of the instants that the robust pass uses: every `stride`-th instant
// (in index order) of those the used observations see.
struct InstantSubsample {
  int stride = 1;
  std::vector<int> used;       // The used observations of the kept instants.
  std::vector<char> left_out;  // Per instant: seen, but not kept.
};

InstantSubsample SubsampleInstants(const BundleProblem& problem, const std::vector<int>& used,
                                   int max_instants) {
  std::vector<char> instant_used(problem.instants.size(), 0);
  for (int j : used) instant_used[problem.observations[j].instant] = 1;
  std::vector<int> rank(problem.instants.size(), -1);
  int num_instants = 0;
  for (size_t i = 0; i < rank.size(); ++i) {
    if (instant_used[i]) rank[i] = num_instants++;
  }
  InstantSubsample sub;
  if (max_instants > 0 && num_instants > max_instants) {
    sub.stride = (num_instants + max_instants - 1) / max_instants;
  }
  sub.left_out.assign(problem.instants.size(), 0);
  for (int j : used) {
    const int i = problem.observations[j].instant;
    if (rank[i] % sub.stride == 0) {
      sub.used.push_back(j);
    } else {
      sub.left_out[i] = 1;
    }
  }
  return sub;
}

// The largest spread of one instant's stamps around their median that the continuous-time model
// takes (clock offsets, phases and rolling readouts are milliseconds to tens of milliseconds; a
// stamp seconds away is a clock that was never synchronized, or a frame grouped into the wrong
// instant).
constexpr int64_t kMaxStampSpreadNs = 500'000'000;

// Continuous-time model: each camera's stamp per instant. Refused, naming the camera and the
// instants: two stamps for one instant, one stamp for two instants (a frame counted twice), and a
// stamp too far from its instant's others. The instant ids need not follow the time order.
Status CheckStamps(const Rig& rig, const BundleProblem& problem) {
  const int nc = static_cast<int>(problem.cameras.size());
  std::vector<std::map<int64_t, int64_t>> stamps(nc);  // Per camera: instant id -> stamp.
  std::map<int64_t, std::vector<int64_t>> of_instant;  // Instant id -> its cameras' stamps.
  for (const BundleObservation& o : problem.observations) {
    if (o.time_ns < 0) continue;
    const int64_t id = problem.instants[o.instant].id.value();
    auto [it, inserted] = stamps[o.camera].emplace(id, o.time_ns);
    if (!inserted && it->second != o.time_ns) {
      return InvalidArgument("camera '" + rig.cameras[o.camera].id + "': instant " +
                             std::to_string(id) + " has two timestamps (" +
                             std::to_string(it->second) + " and " + std::to_string(o.time_ns) +
                             " ns)");
    }
    if (inserted) of_instant[id].push_back(o.time_ns);
  }
  for (int c = 0; c < nc; ++c) {
    std::map<int64_t, int64_t> instant_of_stamp;
    for (const auto& [id, stamp] : stamps[c]) {
      auto [it, fresh] = instant_of_stamp.emplace(stamp, id);
      if (!fresh) {
        return InvalidArgument("camera '" + rig.cameras[c].id + "': instants " +
                               std::to_string(it->second) + " and " + std::to_string(id) +
                               " have the same timestamp (" + std::to_string(stamp) +
                               " ns): one frame cannot be two instants");
      }
    }
  }
  for (auto& [id, list] : of_instant) {
    std::sort(list.begin(), list.end());
  }
  for (int c = 0; c < nc; ++c) {
    for (const auto& [id, stamp] : stamps[c]) {
      const std::vector<int64_t>& list = of_instant[id];
      const int64_t median = list[list.size() / 2];
      if (std::abs(stamp - median) > kMaxStampSpreadNs) {
        return InvalidArgument(fmt::format(
            "camera '{}': its timestamp at instant {} is {:.3f} s from the other cameras' at that "
            "instant; plumb models clock offsets of up to {:.1f} s: the cameras need a common "
            "clock "
            "or a trigger (or the instant groups frames that are not simultaneous)",
            rig.cameras[c].id, id, 1e-9 * static_cast<double>(stamp - median),
            1e-9 * static_cast<double>(kMaxStampSpreadNs)));
      }
    }
  }
  return Status::Ok();
}

// Per instant, the median of its cameras' stamps (-1 when none has one).
void SetReferenceTimes(BundleProblem* problem) {
  std::vector<std::vector<int64_t>> stamps(problem->instants.size());
  for (const BundleObservation& o : problem->observations) {
    if (o.time_ns < 0) continue;
    std::vector<int64_t>& list = stamps[o.instant];
    if (std::find(list.begin(), list.end(), o.time_ns) == list.end()) list.push_back(o.time_ns);
  }
  for (size_t i = 0; i < stamps.size(); ++i) {
    std::vector<int64_t>& list = stamps[i];
    if (list.empty()) {
      problem->instants[i].reference_time_ns = -1;
      continue;
    }
    std::nth_element(list.begin(), list.begin() + list.size() / 2, list.end());
    problem->instants[i].reference_time_ns = list[list.size() / 2];
  }
}

// Holds the time parameters of cameras with too few beads at moving instants (nothing else
// constrains them); returns how many parameters remain free.
int HoldUnconstrainedTimes(int min_timed_beads, BundleProblem* problem) {
  std::vector<int> timed(problem->cameras.size(), 0);
  for (const BundleObservation& o : problem->observations) {
    const BundleInstant& in = problem->instants[o.instant];
    if (!o.inlier || o.time_ns < 0 || in.reference_time_ns < 0) continue;
    if (in.velocity.squaredNorm() > 0.0 || in.origin_velocity.squaredNorm() > 0.0) {
      ++timed[o.camera];
    }
  }
  int free = 0;
  for (size_t c = 0; c < problem->cameras.size(); ++c) {
    BundleCamera& cam = problem->cameras[c];
    if (!cam.active) continue;
    if (timed[c] < min_timed_beads && (cam.estimate_time_offset || cam.estimate_line_delay)) {
      PLUMB_LOG(kInfo, kLogCategory)
          << "bundle: camera " << c << " has " << timed[c]
          << " beads at moving instants: its time offset and line delay are held";
      cam.estimate_time_offset = cam.estimate_line_delay = false;
    }
    free += (cam.estimate_time_offset ? 1 : 0) + (cam.estimate_line_delay ? 1 : 0);
  }
  return free;
}

// The passes of SolveNetworkBundle over one problem, and the state they share: the residual
// length of every used observation at the current estimate, the parameter blocks and the Ceres
// problem over them, and the pass count. Stages: RobustPass, LeastSquaresPasses, Summarize.
class BundlePasses {
 public:
  // `used` (UsedObservations, not empty) are all marked inliers.
  BundlePasses(const NetworkBundleOptions& options, std::vector<int> used, BundleProblem* problem)
      : options_(options),
        problem_(problem),
        used_(std::move(used)),
        error_(problem->observations.size(), 0.0),
        blocks_(*problem),
        bundle_(options, *problem, used_, &blocks_) {
    ComputeErrors();
    // A bead behind a camera at the start cannot enter Ceres (its cost is undefined).
    for (int j : used_) {
      if (!std::isfinite(error_[j])) problem_->observations[j].inlier = false;
    }
    for (int j : used_) {
      if (problem_->observations[j].inlier) initial_cost_ += 0.5 * error_[j] * error_[j];
    }
    const int n = static_cast<int>(used_.size());
    k_sigma_ = options.outlier_threshold_sigmas > 0.0
                   ? options.outlier_threshold_sigmas
                   : std::max(4.0, std::sqrt(2.0 * std::log(2.0 * n)));
  }

  // Pass 1, with the robust loss (skipped for RobustLoss::kNone). On a regular subsample of the
  // instants when there are many: the robust pass only has to bring the cameras close enough to
  // tell the outliers; the directions of the instants it leaves out are then fitted to its
  // cameras before the least-squares passes.
  Status RobustPass() {
    if (options_.loss == RobustLoss::kNone) return Status::Ok();
    const double scale =
        options_.loss_scale_px > 0.0 ? options_.loss_scale_px : std::max(1.0, 2.0 * InlierMedian());
    ceres::LossFunction* loss = MakeLossFunction(options_.loss, scale).release();
    const InstantSubsample sub = SubsampleInstants(*problem_, used_, options_.robust_max_instants);
    const std::string loss_name = std::string(RobustLossName(options_.loss)) + " loss";
    if (sub.stride == 1) {
      bundle_.SyncEnabled(*problem_);
      last_ = bundle_.Solve(loss, options_.robust_function_tolerance, ++pass_, loss_name);
    } else {
      CeresBundle robust(options_, *problem_, sub.used, &blocks_);
      robust.SyncEnabled(*problem_);
      last_ = robust.Solve(loss, options_.robust_function_tolerance, ++pass_,
                           loss_name + ", every " + std::to_string(sub.stride) + " instants");
    }
    iterations_ += last_.iterations;
    if (!last_.usable) return NotConverged("bundle: the robust pass failed: " + last_.report);
    blocks_.CopyTo(problem_);
    if (sub.stride > 1) {
      RefineDirections(sub.left_out, scale, 3, ResolveNumThreads(options_.num_threads), problem_);
      blocks_.LoadDirections(*problem_);  // In place: both Ceres problems point into `blocks_`.
    }
    ComputeErrors();
    return Status::Ok();
  }

  // Least-squares passes with outlier rejection until the inlier set is stable (at most
  // max_outlier_rounds rejections; none when it is 0 and the robust pass ran). `settled`: the
  // state is already a least-squares solve (the continuous-time rounds' last, whose refitted
  // motion would move no offset by time_tolerance_ns): it stands unless the inliers change.
  Status LeastSquaresPasses(bool settled) {
    const bool reject = options_.max_outlier_rounds > 0;
    if (!reject && options_.loss != RobustLoss::kNone) return Status::Ok();
    bool final_pass_ok = settled;
    for (int round = 0;; ++round) {
      if (reject) {
        const int changed = RejectOutliers();
        if (final_pass_ok && changed == 0) break;
      } else if (final_pass_ok) {
        break;
      }
      bundle_.SyncEnabled(*problem_);
      last_ = bundle_.Solve(nullptr, options_.function_tolerance, ++pass_, "least squares");
      iterations_ += last_.iterations;
      if (!last_.usable) {
        return NotConverged("bundle: a least-squares pass failed: " + last_.report);
      }
      blocks_.CopyTo(problem_);
      ComputeErrors();
      final_pass_ok = true;
      if (round >= options_.max_outlier_rounds) break;  // This solve stands.
    }
    return Status::Ok();
  }

  // Continuous-time model, a round before the final passes: the outliers flagged at the current
  // residuals (when rejection is on), then one least-squares solve at `function_tolerance`.
  // Returns the solve's cost decrease, px^2.
  StatusOr<double> MotionRound(double function_tolerance) {
    if (options_.max_outlier_rounds > 0) RejectOutliers();
    bundle_.SyncEnabled(*problem_);
    last_ = bundle_.Solve(nullptr, function_tolerance, ++pass_, "least squares, motion round");
    iterations_ += last_.iterations;
    if (!last_.usable) return NotConverged("bundle: a least-squares pass failed: " + last_.report);
    blocks_.CopyTo(problem_);
    ComputeErrors();
    return last_.initial_cost - last_.final_cost;
  }

  // Noise variance per coordinate at the current estimate, px^2: 2 cost / (2 inliers - free
  // parameters), the summary's sigma_px squared.
  double NoiseVariance() const {
    const NetworkBundleSummary s = Summarize();
    return s.sigma_px * s.sigma_px;
  }

  // The statistics over the final inliers.
  NetworkBundleSummary Summarize() const {
    NetworkBundleSummary summary;
    summary.num_observations = static_cast<int>(used_.size());
    summary.initial_cost = initial_cost_;
    summary.iterations = iterations_;
    summary.outlier_threshold_px = outlier_threshold_px_;
    double cost = 0.0;
    int inliers = 0;
    BlockUsage usage(*problem_);
    for (int j : used_) {
      const BundleObservation& o = problem_->observations[j];
      if (!o.inlier) continue;
      cost += 0.5 * error_[j] * error_[j];
      ++inliers;
      usage.Add(*problem_, o);
    }
    summary.passes = pass_;
    summary.final_cost = cost;
    summary.num_inliers = inliers;
    summary.num_outliers = summary.num_observations - inliers;
    summary.num_parameters = usage.NumParameters(options_.parameterization);
    summary.rms_px = inliers > 0 ? std::sqrt(2.0 * cost / inliers) : 0.0;
    const int dof = 2 * inliers - summary.num_parameters;
    summary.sigma_px = dof > 0 ? std::sqrt(2.0 * cost / dof) : 0.0;
    summary.success = last_.usable;
    summary.converged = last_.converged;
    std::ostringstream msg;
    msg << "bundle: " << pass_ << " passes, " << summary.iterations << " iterations, " << inliers
        << " inlier beads, " << summary.num_outliers << " outliers (threshold "
        << summary.outlier_threshold_px << " px), rms " << summary.rms_px << " px"
        << (last_.converged ? "" : " (iteration limit reached)");
    summary.message = msg.str();
    return summary;
  }

  bool Converged() const { return last_.converged; }
  int NumPasses() const { return pass_; }

  // Continuous-time model: the largest Gauss-Newton step of one estimated time offset with
  // every other parameter held, ns, at the current state: -(J^T r) / (J^T J) over the camera's
  // inliers, J = d residual / d offset by a central difference of 10 us. Zero when no offset is
  // estimated.
  double LargestHeldOffsetStep() {
    const double step_ns = 1e4;
    std::vector<double> jtj(problem_->cameras.size(), 0.0);
    std::vector<double> jtr(problem_->cameras.size(), 0.0);
    for (size_t c = 0; c < problem_->cameras.size(); ++c) {
      BundleCamera& cam = problem_->cameras[c];
      if (!cam.estimate_time_offset) continue;
      const double offset = cam.time_offset_ns;
      for (int j : used_) {
        const BundleObservation& o = problem_->observations[j];
        if (o.camera != static_cast<int>(c) || !o.inlier) continue;
        Eigen::Vector2d plus, minus;
        cam.time_offset_ns = offset + step_ns;
        const bool ok = problem_->Residual(o, &plus);
        cam.time_offset_ns = offset - step_ns;
        if (ok && problem_->Residual(o, &minus)) {
          const Eigen::Vector2d d = (plus - minus) / (2.0 * step_ns);
          jtj[c] += d.squaredNorm();
          jtr[c] += d.dot(0.5 * (plus + minus));
        }
      }
      cam.time_offset_ns = offset;
    }
    double largest = 0.0;
    for (size_t c = 0; c < jtj.size(); ++c) {
      if (jtj[c] > 0.0) largest = std::max(largest, std::abs(jtr[c] / jtj[c]));
    }
    return largest;
  }

  // Continuous-time model: the instants' motion from the current directions, into the costs.
  int RefitMotion() {
    const int moving = FitInstantMotion(options_.motion_window, options_.motion_degree,
                                        options_.motion_max_gap_s, problem_);
    blocks_.LoadMotion(*problem_);
    ComputeErrors();
    return moving;
  }

 private:
  // Residual lengths at the current state (infinite when the bead is behind the camera).
  void ComputeErrors() {
    for (int j : used_) {
      Eigen::Vector2d r;
      error_[j] = problem_->Residual(problem_->observations[j], &r)
                      ? r.norm()
                      : std::numeric_limits<double>::infinity();
    }
  }

  // Flags the outliers at the threshold of the current robust noise estimate; returns how many
  // observations changed.
  int RejectOutliers() {
    const double sigma = InlierMedian() / kRayleighMedian;
    outlier_threshold_px_ = std::max(options_.min_outlier_threshold_px, k_sigma_ * sigma);
    return FlagOutliers(outlier_threshold_px_);
  }

  double InlierMedian() const {
    std::vector<double> e;
    e.reserve(used_.size());
    for (int j : used_) {
      if (problem_->observations[j].inlier && std::isfinite(error_[j])) e.push_back(error_[j]);
    }
    return e.empty() ? 0.0 : UpperMedian(std::move(e));
  }

  // Marks the used observations with a residual longer than `threshold` outliers and the others
  // inliers; returns how many changed.
  int FlagOutliers(double threshold) {
    int changed = 0;
    for (int j : used_) {
      const bool in = error_[j] <= threshold;
      if (in != problem_->observations[j].inlier) ++changed;
      problem_->observations[j].inlier = in;
    }
    return changed;
  }

  const NetworkBundleOptions& options_;
  BundleProblem* problem_;
  std::vector<int> used_;
  std::vector<double> error_;  // Per observation of the problem; set for the used ones.
  ParameterBlocks blocks_;
  CeresBundle bundle_;  // Over every used observation; points into blocks_.
  double initial_cost_ = 0.0;
  double k_sigma_ = 0.0;  // Outlier threshold in robust standard deviations.
  double outlier_threshold_px_ = 0.0;
  int pass_ = 0;
  int iterations_ = 0;
  PassResult last_;
};

// Continuous-time model: the rounds before the final least-squares passes, each one solve at
// motion_function_tolerance and the motion refitted from its directions, until the next round
// would change no offset by more than time_tolerance_ns, predicted at the refitted motion by
// LargestHeldOffsetStep (16 cameras x 3000 instants, free running: 6.9 us predicted where the
// next round moved 6.3 us; synchronized data: 3 ns where it moved 0); at most
// max_time_rounds - 1 (the final passes are the last round). Returns the number of rounds;
// `moving` gets the refit's count, `settled` whether the last prediction was within the
// tolerance (the final passes then solve again only if the inliers change).
StatusOr<int> MotionRounds(const NetworkBundleOptions& options, BundlePasses* passes,
                           BundleProblem* problem, int* moving, bool* settled) {
  *settled = false;
  int rounds = 0;
  while (rounds + 1 < options.max_time_rounds) {
    std::vector<double> before;
    for (const BundleCamera& cam : problem->cameras) before.push_back(cam.time_offset_ns);
    PLUMB_ASSIGN_OR_RETURN(const double decrease,
                           passes->MotionRound(options.motion_function_tolerance));
    const double variance = passes->NoiseVariance();
    ++rounds;
    double change = 0.0;
    for (size_t c = 0; c < problem->cameras.size(); ++c) {
      change = std::max(change, std::abs(problem->cameras[c].time_offset_ns - before[c]));
    }
    *moving = passes->RefitMotion();
    // The next round's offset change, predicted at the refitted motion.
    const double predicted = passes->LargestHeldOffsetStep();
    PLUMB_LOG(kDebug, kLogCategory)
        << "bundle: time round " << rounds << ", largest offset change " << change
        << " ns, next predicted " << predicted << " ns, cost decrease "
        << decrease / std::max(variance, 1e-300) << " noise variances, " << *moving
        << " moving instants";
    if (predicted < options.time_tolerance_ns) {
      *settled = true;
      break;
    }
  }
  return rounds;
}

}  // namespace

static_assert(kMotionSize == 12, "BundleInstant::Motion has the layout of the timed cost");

std::array<double, 12> BundleInstant::Motion() const {
  std::array<double, kMotionSize> m{};
  for (int k = 0; k < 3; ++k) {
    m[k] = velocity[k];
    m[3 + k] = acceleration[k];
    m[kMotionOrigin + k] = origin_velocity[k];
    m[kMotionOrigin + 3 + k] = origin_acceleration[k];
  }
  return m;
}

int BundleParameterization::NumFreeCameraParams() const {
  int n = (estimate_intrinsics ? 4 : 0) + (estimate_skew ? 1 : 0);
  for (bool b : estimate_distortion) n += b ? 1 : 0;
  return n;
}

Status BundleParameterization::Check(int num_cameras) const {
  if (gauge_camera < 0 || gauge_camera >= num_cameras) {
    return InvalidArgument("BundleParameterization.gauge_camera " + std::to_string(gauge_camera) +
                           " is not a camera index (0.." + std::to_string(num_cameras - 1) + ")");
  }
  return Status::Ok();
}

Status BundleProblem::Check() const {
  const int nc = static_cast<int>(cameras.size());
  const int ni = static_cast<int>(instants.size());
  const int nh = static_cast<int>(fixed_points.size());
  const int nb = static_cast<int>(bead_distances_m.size());
  if (nc == 0) return InvalidArgument("bundle: no camera");
  if (nb == 0) return InvalidArgument("bundle: no bead distance");
  for (int c = 0; c < nc; ++c) {
    if (!cameras[c].intrinsics.AllFinite() || !cameras[c].cam_from_world.translation.allFinite() ||
        !cameras[c].cam_from_world.rotation.coeffs().allFinite()) {
      return InvalidArgument("bundle: camera " + std::to_string(c) + " has non-finite parameters");
    }
  }
  for (int h = 0; h < nh; ++h) {
    if (!fixed_points[h].allFinite()) {
      return InvalidArgument("bundle: fixed point " + std::to_string(h) + " is not finite");
    }
  }
  for (int i = 0; i < ni; ++i) {
    const BundleInstant& in = instants[i];
    if (in.hanging < 0 || in.hanging >= nh) {
      return InvalidArgument("bundle: instant " + std::to_string(in.id.value()) +
                             " refers to hanging index " + std::to_string(in.hanging));
    }
    if (!in.direction.allFinite() || std::abs(in.direction.norm() - 1.0) > 1e-6) {
      return InvalidArgument("bundle: instant " + std::to_string(in.id.value()) +
                             " has no unit direction");
    }
    if (IsFree(in.hanging) && !in.origin.allFinite()) {
      return InvalidArgument("bundle: wand instant " + std::to_string(in.id.value()) +
                             " has a non-finite origin");
    }
  }
  if (continuous_time) {
    for (int c = 0; c < nc; ++c) {
      if (!std::isfinite(cameras[c].time_offset_ns) || !std::isfinite(cameras[c].line_delay_ns)) {
        return InvalidArgument("bundle: camera " + std::to_string(c) +
                               " has a non-finite time offset or line delay");
      }
    }
    for (const BundleInstant& in : instants) {
      if (!in.velocity.allFinite() || !in.acceleration.allFinite() ||
          !in.origin_velocity.allFinite() || !in.origin_acceleration.allFinite()) {
        return InvalidArgument("bundle: instant " + std::to_string(in.id.value()) +
                               " has a non-finite motion");
      }
    }
  }
  for (size_t j = 0; j < observations.size(); ++j) {
    const BundleObservation& o = observations[j];
    if (o.camera < 0 || o.camera >= nc || o.instant < 0 || o.instant >= ni || o.bead < 0 ||
        o.bead >= nb || !o.uv.allFinite()) {
      return InvalidArgument("bundle: observation " + std::to_string(j) +
                             " has an index out of range or a non-finite pixel");
    }
  }
  return Status::Ok();
}

bool BundleProblem::AnyFree() const {
  return std::find(free_hangings.begin(), free_hangings.end(), 1) != free_hangings.end();
}

bool BundleProblem::AnyFixed() const {
  for (size_t h = 0; h < fixed_points.size(); ++h) {
    if (!IsFree(static_cast<int>(h))) return true;
  }
  return false;
}

bool BundleProblem::Residual(const BundleObservation& obs, Eigen::Vector2d* residual) const {
  const BundleCamera& cam = cameras[obs.camera];
  if (!cam.active) return false;
  const Eigen::Vector3d bead = OriginAt(obs) + bead_distances_m[obs.bead] * DirectionAt(obs);
  Eigen::Vector2d pixel;
  if (!cam.intrinsics.Project(cam.cam_from_world * bead, &pixel)) return false;
  *residual = pixel - obs.uv;
  return true;
}

std::vector<char> BundleProblem::ObservedInstants() const {
  std::vector<char> seen(instants.size(), 0);
  for (const BundleObservation& o : observations) {
    if (o.inlier && cameras[o.camera].active) seen[o.instant] = 1;
  }
  return seen;
}

double BundleProblem::ObservationDelay(const BundleObservation& obs) const {
  const BundleInstant& in = instants[obs.instant];
  if (!continuous_time || obs.time_ns < 0 || in.reference_time_ns < 0) return 0.0;
  const BundleCamera& cam = cameras[obs.camera];
  return static_cast<double>(obs.time_ns - in.reference_time_ns) * 1e-9 +
         (cam.time_offset_ns + cam.line_delay_ns * obs.uv.y()) * 1e-9;
}

Eigen::Vector3d BundleProblem::DirectionAt(const BundleObservation& obs) const {
  const BundleInstant& in = instants[obs.instant];
  if (!continuous_time) return in.direction;
  return MovedDirection(in.direction, in.Motion().data(), ObservationDelay(obs), nullptr, nullptr);
}

Eigen::Vector3d BundleProblem::OriginAt(const BundleObservation& obs,
                                        Eigen::Vector3d* d_tau) const {
  const BundleInstant& in = instants[obs.instant];
  if (!continuous_time || !IsFree(in.hanging)) {
    if (d_tau != nullptr) d_tau->setZero();
    return OriginOf(obs.instant);
  }
  return MovedOrigin(in.origin, in.Motion().data() + kMotionOrigin, ObservationDelay(obs), d_tau);
}

BundleProblem BundleProblemFromDataset(const Dataset& dataset) {
  BundleProblem p;
  p.bead_distances_m = dataset.rig.string.bead_distances_m;
  p.cameras.resize(dataset.rig.cameras.size());
  std::map<int, int> hanging_index;
  std::map<int64_t, int> instant_hanging;
  for (const BeadPoint& pt : dataset.points) {
    hanging_index.emplace(pt.hanging.value(), 0);
    instant_hanging.emplace(pt.instant.value(), pt.hanging.value());
  }
  for (auto& [id, index] : hanging_index) {
    index = static_cast<int>(p.hanging_ids.size());
    p.hanging_ids.push_back(HangingId(id));
  }
  p.fixed_points.assign(p.hanging_ids.size(), Eigen::Vector3d::Zero());
  if (dataset.rig.string.AnyFree()) {
    p.free_hangings.assign(p.hanging_ids.size(), 0);
    for (size_t h = 0; h < p.hanging_ids.size(); ++h) {
      p.free_hangings[h] =
          dataset.rig.string.MotionOf(p.hanging_ids[h].value()) == StringMotion::kFree ? 1 : 0;
    }
  }
  std::unordered_map<int64_t, int> instant_index;
  instant_index.reserve(instant_hanging.size());
  for (const auto& [id, hanging] : instant_hanging) {
    instant_index[id] = static_cast<int>(p.instants.size());
    BundleInstant in;
    in.id = InstantId(id);
    in.hanging = hanging_index[hanging];
    p.instants.push_back(in);
  }
  p.observations.reserve(dataset.points.size());
  for (size_t j = 0; j < dataset.points.size(); ++j) {
    const BeadPoint& pt = dataset.points[j];
    BundleObservation o;
    o.camera = pt.camera.value();
    o.instant = instant_index[pt.instant.value()];
    o.bead = pt.bead;
    o.uv = pt.uv;
    o.point = static_cast<int>(j);
    o.time_ns = pt.time_ns;
    p.observations.push_back(o);
    if (pt.time_ns >= 0) {
      int64_t& t = p.instants[o.instant].time_ns;
      t = t < 0 ? pt.time_ns : std::min(t, pt.time_ns);
    }
  }
  return p;
}

Status NetworkBundleOptions::Check(int num_cameras) const {
  PLUMB_RETURN_IF_ERROR(parameterization.Check(num_cameras));
  if (!(loss_scale_px >= 0.0) || !std::isfinite(loss_scale_px)) {
    return InvalidArgument("NetworkBundleOptions.loss_scale_px must be >= 0");
  }
  if (!(outlier_threshold_sigmas >= 0.0) || !std::isfinite(outlier_threshold_sigmas)) {
    return InvalidArgument("NetworkBundleOptions.outlier_threshold_sigmas must be >= 0");
  }
  if (!(min_outlier_threshold_px >= 0.0)) {
    return InvalidArgument("NetworkBundleOptions.min_outlier_threshold_px must be >= 0");
  }
  if (max_outlier_rounds < 0) {
    return InvalidArgument("NetworkBundleOptions.max_outlier_rounds must be >= 0");
  }
  if (max_iterations <= 0) {
    return InvalidArgument("NetworkBundleOptions.max_iterations must be > 0");
  }
  if (!(function_tolerance > 0.0) || !(robust_function_tolerance > 0.0) ||
      !(gradient_tolerance > 0.0) || !(parameter_tolerance > 0.0)) {
    return InvalidArgument("NetworkBundleOptions tolerances must be > 0");
  }
  if (num_threads < 0) return InvalidArgument("NetworkBundleOptions.num_threads must be >= 0");
  if (robust_max_instants < 0) {
    return InvalidArgument("NetworkBundleOptions.robust_max_instants must be >= 0");
  }
  if (max_time_rounds < 1 || !(time_tolerance_ns > 0.0) || !(motion_function_tolerance > 0.0) ||
      motion_window < 3 || (motion_degree != 2 && motion_degree != 3) ||
      !(motion_max_gap_s > 0.0) || min_timed_beads < 0) {
    return InvalidArgument(
        "NetworkBundleOptions: max_time_rounds >= 1, time_tolerance_ns > 0, "
        "motion_function_tolerance > 0, motion_window >= 3, motion_degree 2 or 3, "
        "motion_max_gap_s > 0 and min_timed_beads >= 0 are needed");
  }
  return Status::Ok();
}

StatusOr<bool> SetUpContinuousTime(const Rig& rig, int gauge_camera, BundleProblem* problem) {
  const int nc = static_cast<int>(problem->cameras.size());
  if (rig.NumCameras() != nc) {
    return InvalidArgument("continuous time: the rig has " + std::to_string(rig.NumCameras()) +
                           " cameras, the bundle " + std::to_string(nc));
  }
  std::vector<char> stamped(nc, 0), unstamped(nc, 0);
  for (const BundleObservation& o : problem->observations) {
    (o.time_ns >= 0 ? stamped : unstamped)[o.camera] = 1;
  }
  int num_stamped = 0;
  for (int c = 0; c < nc; ++c) {
    if (unstamped[c] && rig.cameras[c].shutter == Shutter::kRolling) {
      return InvalidArgument(
          "camera '" + rig.cameras[c].id +
          "' has a rolling shutter but observations without a timestamp (time_ns): its rows "
          "are exposed at different times, which only timestamps let plumb model");
    }
    if (stamped[c] && unstamped[c]) {
      return InvalidArgument("camera '" + rig.cameras[c].id +
                             "' has observations with and without timestamps (time_ns)");
    }
    num_stamped += stamped[c];
  }
  problem->continuous_time = false;
  problem->time_reference_camera = -1;
  if (num_stamped < 2) return false;
  PLUMB_RETURN_IF_ERROR(CheckStamps(rig, *problem));
  problem->continuous_time = true;
  SetReferenceTimes(problem);
  int reference =
      gauge_camera >= 0 && gauge_camera < nc && stamped[gauge_camera] ? gauge_camera : -1;
  for (int c = 0; c < nc && reference < 0; ++c) {
    if (stamped[c]) reference = c;
  }
  problem->time_reference_camera = reference;
  for (int c = 0; c < nc; ++c) {
    BundleCamera& cam = problem->cameras[c];
    const CameraInfo& info = rig.cameras[c];
    cam.estimate_time_offset = stamped[c] && c != reference;
    if (!cam.estimate_time_offset) cam.time_offset_ns = 0.0;
    const bool rolling = info.shutter == Shutter::kRolling;
    cam.estimate_line_delay = rolling && !info.LineDelayGiven();
    cam.line_delay_ns = rolling && info.LineDelayGiven() ? info.line_delay_ns : 0.0;
  }
  return true;
}

int FitInstantMotion(int window, int degree, double max_gap_s, BundleProblem* problem) {
  const std::vector<char> observed = problem->ObservedInstants();
  std::map<int, std::vector<int>> by_hanging;
  for (size_t i = 0; i < problem->instants.size(); ++i) {
    BundleInstant& in = problem->instants[i];
    in.velocity.setZero();
    in.acceleration.setZero();
    in.origin_velocity.setZero();
    in.origin_acceleration.setZero();
    if (observed[i] && in.reference_time_ns >= 0) {
      by_hanging[in.hanging].push_back(static_cast<int>(i));
    }
  }
  const int half = std::max(1, window / 2);
  const int64_t max_gap_ns = static_cast<int64_t>(max_gap_s * 1e9);
  int moving = 0;
  for (auto& [hanging, list] : by_hanging) {
    std::sort(list.begin(), list.end(), [&](int a, int b) {
      return problem->instants[a].reference_time_ns < problem->instants[b].reference_time_ns;
    });
    const int n = static_cast<int>(list.size());
    // [run_begin[k], run_end[k]): the run of instants without a gap that holds k.
    std::vector<int> run_begin(n, 0), run_end(n, n);
    for (int k = 1; k < n; ++k) {
      const int64_t gap = problem->instants[list[k]].reference_time_ns -
                          problem->instants[list[k - 1]].reference_time_ns;
      run_begin[k] = gap > max_gap_ns ? k : run_begin[k - 1];
    }
    for (int k = n - 2; k >= 0; --k) {
      const int64_t gap = problem->instants[list[k + 1]].reference_time_ns -
                          problem->instants[list[k]].reference_time_ns;
      run_end[k] = gap > max_gap_ns ? k + 1 : run_end[k + 1];
    }
    for (int k = 0; k < n; ++k) {
      const int lo_run = run_begin[k], hi_run = run_end[k];
      if (hi_run - lo_run < 3) continue;
      // A window of up to 2 half + 1 instants around k, shifted to stay inside the run.
      int lo = std::max(lo_run, k - half), hi = std::min(hi_run, k + half + 1);
      const int size = std::min(hi_run - lo_run, 2 * half + 1);
      if (hi - lo < size) {
        if (lo == lo_run) hi = lo + size;
        if (hi == hi_run) lo = hi - size;
      }
      BundleInstant& in = problem->instants[list[k]];
      // A free wand's origin moves too: its quadratic is fitted alongside the direction's.
      const bool free_wand = problem->IsFree(hanging);
      // A cubic needs 5 instants to be a fit rather than an interpolation.
      const int terms = degree == 3 && hi - lo >= 5 ? 4 : 3;
      Eigen::MatrixXd a(hi - lo, terms), b(hi - lo, free_wand ? 6 : 3);
      for (int m = lo; m < hi; ++m) {
        const BundleInstant& other = problem->instants[list[m]];
        const double tau =
            static_cast<double>(other.reference_time_ns - in.reference_time_ns) * 1e-9;
        a(m - lo, 0) = 1.0;
        a(m - lo, 1) = tau;
        a(m - lo, 2) = 0.5 * tau * tau;
        if (terms == 4) a(m - lo, 3) = tau * tau * tau / 6.0;
        b.row(m - lo).head<3>() = other.direction.transpose();
        if (free_wand) b.row(m - lo).tail<3>() = other.origin.transpose();
      }
      const Eigen::MatrixXd coef = a.colPivHouseholderQr().solve(b);
      if (!coef.allFinite()) continue;
      in.velocity = coef.row(1).head<3>().transpose();
      in.acceleration = coef.row(2).head<3>().transpose();
      if (free_wand) {
        in.origin_velocity = coef.row(1).tail<3>().transpose();
        in.origin_acceleration = coef.row(2).tail<3>().transpose();
      }
      ++moving;
    }
  }
  return moving;
}

StatusOr<NetworkBundleSummary> SolveNetworkBundle(const NetworkBundleOptions& options,
                                                  BundleProblem* problem) {
  const auto start = std::chrono::steady_clock::now();
  PLUMB_RETURN_IF_ERROR(problem->Check());
  PLUMB_RETURN_IF_ERROR(options.Check(static_cast<int>(problem->cameras.size())));
  const BundleParameterization& par = options.parameterization;
  if (!problem->cameras[par.gauge_camera].active) {
    return FailedPrecondition("bundle: the gauge camera " + std::to_string(par.gauge_camera) +
                              " is not active");
  }
  std::vector<int> used = UsedObservations(problem);
  if (used.empty()) return FailedPrecondition("bundle: no observation of an active camera");

  int moving = 0;
  if (problem->continuous_time) {
    moving = FitInstantMotion(options.motion_window, options.motion_degree,
                              options.motion_max_gap_s, problem);
    if (HoldUnconstrainedTimes(options.min_timed_beads, problem) == 0) {
      // Nothing to estimate (no instant has close neighbours in time, or no offset is free):
      // every observation is taken at its instant's direction, as in the synchronized model.
      PLUMB_LOG(kInfo, kLogCategory) << "bundle: no time parameter to estimate (" << moving
                                     << " moving instants): continuous time is off";
      problem->continuous_time = false;
    }
  }
  BundlePasses passes(options, std::move(used), problem);
  PLUMB_RETURN_IF_ERROR(passes.RobustPass());
  int rounds = 0;
  bool settled = false;
  if (problem->continuous_time) {
    moving = passes.RefitMotion();
    PLUMB_ASSIGN_OR_RETURN(rounds, MotionRounds(options, &passes, problem, &moving, &settled));
  }
  const int passes_before = passes.NumPasses();
  PLUMB_RETURN_IF_ERROR(passes.LeastSquaresPasses(settled));
  if (problem->continuous_time && passes.NumPasses() > passes_before) ++rounds;
  NetworkBundleSummary summary = passes.Summarize();
  summary.time_rounds = rounds;
  summary.num_moving_instants = problem->continuous_time ? moving : 0;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!passes.Converged()) {
    PLUMB_LOG(kWarning, kLogCategory) << summary.message;
  }
  return summary;
}

}  // namespace plumb
