// SPDX-License-Identifier: Apache-2.0
// Numeric constants of the solver, each defined once.
#pragma once

namespace plumb {

constexpr double kPi = 3.14159265358979323846;
// Degrees to radians (multiply); call sites that divide by 180 keep doing so (other rounding).
constexpr double kDegToRad = kPi / 180.0;
// 1 / Phi^-1(3/4): the standard deviation of a normal variable is kMadToSigma times its median
// absolute deviation.
constexpr double kMadToSigma = 1.482602218505602;

}  // namespace plumb
