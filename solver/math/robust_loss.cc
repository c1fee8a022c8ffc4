// SPDX-License-Identifier: Apache-2.0
// Names and Ceres functions of the robust losses.
#include "solver/math/robust_loss.h"

namespace plumb {
namespace {

constexpr RobustLoss kAllLosses[] = {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy};

}  // namespace

const char* RobustLossName(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone:
      return "none";
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
  }
  return "?";
}

bool ParseRobustLoss(const std::string& text, RobustLoss* loss) {
  for (RobustLoss l : kAllLosses) {
    if (text == RobustLossName(l)) {
      *loss = l;
      return true;
    }
  }
  return false;
}

std::vector<std::string> RobustLossNames() {
  std::vector<std::string> names;
  for (RobustLoss l : kAllLosses) names.push_back(RobustLossName(l));
  return names;
}

std::unique_ptr<ceres::LossFunction> MakeLossFunction(RobustLoss loss, double scale) {
  switch (loss) {
    case RobustLoss::kNone:
      return nullptr;
    case RobustLoss::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case RobustLoss::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
  }
  return nullptr;
}

}  // namespace plumb
