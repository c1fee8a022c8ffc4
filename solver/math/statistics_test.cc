// SPDX-License-Identifier: Apache-2.0
// Tests of the medians and quantiles: the semantics statistics.h promises.
#include "solver/math/statistics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace plumb {
namespace {

TEST(Statistics, MedianOfAnOddCountIsTheMiddleValue) {
  EXPECT_EQ(Median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(UpperMedian({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(Median({5.0}), 5.0);
  EXPECT_EQ(UpperMedian({5.0}), 5.0);
}

TEST(Statistics, EvenCountsTellTheTwoMedians) {
  EXPECT_EQ(Median({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_EQ(UpperMedian({4.0, 1.0, 3.0, 2.0}), 3.0);
  EXPECT_EQ(Median({-1.0, 7.0}), 3.0);
  EXPECT_EQ(UpperMedian({-1.0, 7.0}), 7.0);
}

TEST(Statistics, NoValuesGiveNaN) {
  EXPECT_TRUE(std::isnan(Median({})));
  EXPECT_TRUE(std::isnan(UpperMedian({})));
}

TEST(Statistics, MediansMatchAFullSortOnRandomData) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 3.0);
  for (int n = 1; n <= 40; ++n) {
    std::vector<double> v(n);
    for (double& x : v) x = normal(rng);
    std::vector<double> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    const double upper = sorted[n / 2];
    const double median = n % 2 == 1 ? upper : 0.5 * (upper + sorted[n / 2 - 1]);
    EXPECT_EQ(UpperMedian(v), upper) << n;
    EXPECT_EQ(Median(v), median) << n;
  }
}

TEST(Statistics, NormalQuantileInvertsTheNormalDistribution) {
  EXPECT_NEAR(NormalQuantile(0.5), 0.0, 1e-12);
  EXPECT_NEAR(NormalQuantile(0.975), 1.959963984540054, 1e-12);
  EXPECT_NEAR(NormalQuantile(0.75), 0.6744897501960817, 1e-12);
  EXPECT_NEAR(1.0 / NormalQuantile(0.75), 1.482602218505602, 1e-12);  // kMadToSigma.
  for (double p : {1e-6, 0.01, 0.3, 0.9, 0.999}) {
    EXPECT_NEAR(NormalQuantile(p), -NormalQuantile(1.0 - p), 1e-9) << p;
    EXPECT_NEAR(0.5 * std::erfc(-NormalQuantile(p) / std::sqrt(2.0)), p, 1e-12 * (1 + p)) << p;
  }
}

TEST(Statistics, ChiSquareQuantileIsWithinTheWilsonHilfertyAccuracy) {
  // Tabulated chi-square quantiles (nu, p, value).
  struct Row {
    double nu, p, value;
  };
  for (const Row& r : {Row{1, 0.95, 3.841459}, Row{2, 0.99, 9.210340}, Row{5, 0.95, 11.070498},
                       Row{10, 0.5, 9.341818}, Row{30, 0.999, 59.702910}}) {
    const double q = ChiSquareQuantile(r.nu, NormalQuantile(r.p));
    EXPECT_NEAR(q, r.value, 0.03 * r.value) << "nu " << r.nu << " p " << r.p;
  }
  EXPECT_EQ(ChiSquareQuantile(1.0, -10.0), 0.0);  // Where the approximation fails.
}

}  // namespace
}  // namespace plumb
