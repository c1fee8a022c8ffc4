// SPDX-License-Identifier: Apache-2.0
// Jacobi-scaled inversion of an information matrix (see information.h).
#include "solver/math/information.h"

#include <Eigen/Eigenvalues>
#include <algorithm>

namespace plumb {

InformationInverse InvertInformation(const Eigen::MatrixXd& information, double variance,
                                     double min_reciprocal_condition) {
  InformationInverse out;
  if (information.size() == 0) {  // Nothing to estimate: nothing unknown.
    out.reciprocal_condition = 1.0;
    return out;
  }
  const Eigen::VectorXd diag = information.diagonal();
  for (int k = 0; k < diag.size(); ++k) {
    if (!(diag(k) > 0.0)) {
      out.outcome = InformationInverse::Outcome::kNoInformation;
      out.uninformed_parameter = k;
      return out;
    }
  }
  const Eigen::VectorXd scale = diag.cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd scaled = scale.asDiagonal() * information * scale.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(scaled);
  const Eigen::VectorXd& ev = eig.eigenvalues();
  const Eigen::Index last = ev.size() - 1;
  out.reciprocal_condition = ev(last) > 0.0 ? std::max(0.0, ev(0)) / ev(last) : 0.0;
  out.weakest_direction = eig.eigenvectors().col(0);
  if (!(out.reciprocal_condition > min_reciprocal_condition)) {
    out.outcome = InformationInverse::Outcome::kSingular;
    return out;
  }
  const Eigen::MatrixXd inv_scaled =
      eig.eigenvectors() * ev.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  out.covariance = variance * scale.asDiagonal() * inv_scaled * scale.asDiagonal();
  return out;
}

}  // namespace plumb
