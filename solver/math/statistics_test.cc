// SPDX-License-Identifier: Apache-2.0
// Tests of the medians and quantiles: the semantics statistics.h promises.
#include "solver/math/statistics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "solver/math/constants.h"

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

// A tabulated quantile: (degrees of freedom, probability, value as printed) and the number of
// decimals printed, which bounds the comparison (half a unit of the last printed digit).
struct TabulatedQuantile {
  double nu, p, value;
  int decimals;
  double Tolerance() const { return 0.5 * std::pow(10.0, -decimals) + 1e-12; }
};

TEST(Statistics, NormalQuantileMatchesTheTables) {
  for (const TabulatedQuantile& t :
       {TabulatedQuantile{0, 0.975, 1.959964, 6}, TabulatedQuantile{0, 0.995, 2.575829, 6},
        TabulatedQuantile{0, 0.999, 3.090232, 6}, TabulatedQuantile{0, 0.9995, 3.290527, 6},
        TabulatedQuantile{0, 0.9, 1.281552, 6}, TabulatedQuantile{0, 1e-6, -4.753424, 6}}) {
    EXPECT_NEAR(NormalQuantile(t.p), t.value, t.Tolerance()) << "p " << t.p;
  }
}

TEST(Statistics, ChiSquareQuantileMatchesTheTables) {
  for (const TabulatedQuantile& t : {
           TabulatedQuantile{1, 0.95, 3.841459, 6},
           TabulatedQuantile{1, 0.999, 10.827566, 6},
           TabulatedQuantile{1, 0.5, 0.454936, 6},
           TabulatedQuantile{1, 0.05, 0.003932, 6},
           TabulatedQuantile{2, 0.99, 9.210340, 6},
           TabulatedQuantile{2, 0.01, 0.020101, 6},
           TabulatedQuantile{4, 0.999, 18.466827, 6},
           TabulatedQuantile{5, 0.95, 11.070498, 6},
           TabulatedQuantile{10, 0.5, 9.341818, 6},
           TabulatedQuantile{10, 0.99, 23.209251, 6},
           TabulatedQuantile{30, 0.999, 59.703064, 6},
           TabulatedQuantile{100, 0.999, 149.4493, 4},
           TabulatedQuantile{100, 0.025, 74.22193, 5},
       }) {
    EXPECT_NEAR(ChiSquareQuantile(t.nu, t.p), t.value, t.Tolerance())
        << "nu " << t.nu << " p " << t.p;
  }
}

TEST(Statistics, ChiSquareQuantileMatchesTheClosedFormsOfOneAndTwoDegrees) {
  // chi^2_1 is the square of a standard normal; chi^2_2 is exponential with mean 2.
  for (double p : {1e-9, 1e-4, 0.01, 0.2, 0.5, 0.8, 0.99, 0.9999, 1.0 - 1e-9}) {
    // The reference rounds 0.5 (1 + p) to a double (an error up to eps); near p = 1 that moves
    // z^2 by |d(z^2)/dP| eps = 2 |z| / phi(z) eps, far more than the quantile's own error.
    const double z = NormalQuantile(0.5 * (1.0 + p));
    const double phi = std::exp(-0.5 * z * z) / std::sqrt(2.0 * kPi);
    const double rounding = 2.0 * std::abs(z) / phi * std::numeric_limits<double>::epsilon();
    EXPECT_NEAR(ChiSquareQuantile(1.0, p), z * z, 1e-12 * (1.0 + z * z) + rounding) << p;
    const double e = -2.0 * std::log1p(-p);
    EXPECT_NEAR(ChiSquareQuantile(2.0, p), e, 1e-12 * (1.0 + e)) << p;
  }
}

TEST(Statistics, ChiSquareQuantileIsMonotoneInTheDegreesOfFreedom) {
  // Non-integer degrees of freedom (the median of a count of beads minus 2 may be 1.5).
  for (double p : {0.1, 0.5, 0.999}) {
    double previous = 0.0;
    for (int k = 1; k <= 16; ++k) {  // nu = 0.5, 1.0, ..., 8.0.
      const double nu = 0.5 * k;
      const double q = ChiSquareQuantile(nu, p);
      EXPECT_GT(q, previous) << "nu " << nu << " p " << p;
      previous = q;
    }
  }
}

TEST(Statistics, QuantilesOutsideTheirDomainAreNotNumbers) {
  EXPECT_EQ(ChiSquareQuantile(3.0, 0.0), 0.0);
  EXPECT_EQ(ChiSquareQuantile(3.0, 1.0), std::numeric_limits<double>::infinity());
  EXPECT_EQ(NormalQuantile(0.0), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(NormalQuantile(1.0), std::numeric_limits<double>::infinity());
  for (double p : {-0.1, 1.5, std::nan("")}) {
    EXPECT_TRUE(std::isnan(NormalQuantile(p))) << p;
    EXPECT_TRUE(std::isnan(ChiSquareQuantile(2.0, p))) << p;
  }
  for (double nu : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    EXPECT_TRUE(std::isnan(ChiSquareQuantile(nu, 0.5))) << nu;
  }
}

}  // namespace
}  // namespace plumb
