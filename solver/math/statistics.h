// SPDX-License-Identifier: Apache-2.0
// Order statistics and quantiles of the solver: one definition of each, with its semantics.
//
// Two medians, because call sites need both and their numbers must not move:
//   Median       the mean of the two middle values for an even count (the textbook median);
//   UpperMedian  the value at index n/2 of the sorted values, i.e. the larger middle value for
//                an even count (always one of the values; what a robust threshold compares with).
// Both are O(n) (std::nth_element on their own copy) and NaN for no values: a caller that wants
// another value for that case says so (`v.empty() ? 0.0 : UpperMedian(v)`).
//
// The quantiles are exact to double precision (Boost.Math's inverses of the distribution
// functions), never an approximation: they decide the distortion model and the misfit warnings.
// Arguments outside the domain give NaN, never an exception.
#pragma once

#include <vector>

namespace plumb {

double Median(std::vector<double> values);
double UpperMedian(std::vector<double> values);

// z with P(N(0, 1) <= z) = p, for p in (0, 1); -inf at 0, +inf at 1.
double NormalQuantile(double p);
// x with P(chi^2_nu <= x) = p, for nu > 0 degrees of freedom (not necessarily an integer) and p
// in [0, 1); 0 at p = 0, +inf at p = 1.
double ChiSquareQuantile(double nu, double p);

}  // namespace plumb
