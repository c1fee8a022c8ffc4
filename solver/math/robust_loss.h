// SPDX-License-Identifier: Apache-2.0
// The robust losses a solver option can name, their names, and the Ceres loss function of each.
#pragma once

#include <ceres/loss_function.h>

#include <memory>
#include <string>
#include <vector>

namespace plumb {

enum class RobustLoss { kNone, kHuber, kCauchy };

// "none", "huber", "cauchy".
const char* RobustLossName(RobustLoss loss);
// The inverse of RobustLossName; false for any other text.
bool ParseRobustLoss(const std::string& text, RobustLoss* loss);
// Every name RobustLossName gives, in enum order (for option lists and messages).
std::vector<std::string> RobustLossNames();

// The Ceres loss of `loss` with threshold `scale` (in the residual's units, > 0); nullptr for
// kNone (plain least squares).
std::unique_ptr<ceres::LossFunction> MakeLossFunction(RobustLoss loss, double scale);

}  // namespace plumb
