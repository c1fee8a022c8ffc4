// SPDX-License-Identifier: Apache-2.0
// Order statistics and quantiles of the solver: one definition of each, with its semantics.
//
// Two medians, because call sites need both and their numbers must not move:
//   Median       the mean of the two middle values for an even count (the textbook median);
//   UpperMedian  the value at index n/2 of the sorted values, i.e. the larger middle value for
//                an even count (always one of the values; what a robust threshold compares with).
// Both are O(n) (std::nth_element on their own copy) and NaN for no values: a caller that wants
// another value for that case says so (`v.empty() ? 0.0 : UpperMedian(v)`).
#pragma once

#include <vector>

namespace plumb {

double Median(std::vector<double> values);
double UpperMedian(std::vector<double> values);

// z with P(N(0, 1) <= z) = p, for p in (0, 1) (bisection on erfc, to double precision).
double NormalQuantile(double p);
// The quantile of chi^2 with `nu` degrees of freedom at the standard-normal quantile `z`
// (Wilson-Hilferty: within a few % of the exact value for nu >= 1 where it is positive; 0 where
// the approximation fails). ChiSquareQuantile(nu, NormalQuantile(p)) is the p-quantile.
double ChiSquareQuantile(double nu, double z);

}  // namespace plumb
