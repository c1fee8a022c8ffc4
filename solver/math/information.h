// SPDX-License-Identifier: Apache-2.0
// The covariance of a least-squares estimate from its information matrix I = J^T J (the
// Jacobian of the residuals at unit noise): I is Jacobi-scaled to a unit diagonal, so that its
// reciprocal condition number says how well the data determine the parameters whatever their
// units, eigen-decomposed, and inverted through the eigen-decomposition. One definition for the
// 1D path (its Schur-reduced information) and the target-based paths. Pure function.
#pragma once

#include <Eigen/Core>

namespace plumb {

struct InformationInverse {
  enum class Outcome {
    kOk,
    kNoInformation,  // A parameter's diagonal entry is not positive: nothing observes it.
    kSingular,       // The reciprocal condition is not above the limit.
  };
  Outcome outcome = Outcome::kOk;
  int uninformed_parameter = -1;      // The first parameter without information.
  double reciprocal_condition = 0.0;  // Smallest / largest eigenvalue of the scaled matrix, >= 0.
  // Unit eigenvector of the smallest eigenvalue, in the scaled coordinates (empty for
  // kNoInformation): the combination of parameters the data determine worst.
  Eigen::VectorXd weakest_direction;
  Eigen::MatrixXd covariance;  // variance * I^-1 (kOk only).
};

// `information` is symmetric; `variance` the noise variance of the residuals (sigma^2).
InformationInverse InvertInformation(const Eigen::MatrixXd& information, double variance,
                                     double min_reciprocal_condition);

}  // namespace plumb
