// Tests predictor/src/metrics/crps.cc against the integral definition of the CRPS, the
// brute-force double sum of evaluation.md 7.2, and closed forms.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "foresight/predictor/metrics.h"

namespace foresight {
namespace {

constexpr double kTolerance = 1e-13;  // m, for values of order 0.1 m

/// (1/M) Σ|x_i - y| - (1/(2M²)) Σ_i Σ_k |x_i - x_k|.
double BruteForceCrps(const std::vector<double>& x, double y) {
  const double m = static_cast<double>(x.size());
  double a = 0.0, b = 0.0;
  for (const double xi : x) {
    a += std::abs(xi - y);
    for (const double xk : x) b += std::abs(xi - xk);
  }
  return a / m - b / (2.0 * m * m);
}

/// ∫ (F_ens(z) - 1[z >= y])² dz, integrated piecewise over the breakpoints (the samples and y),
/// where the integrand is constant: exact, and independent of the estimator's algebra.
double IntegralCrps(const std::vector<double>& x, double y) {
  std::vector<double> points = x;
  points.push_back(y);
  std::sort(points.begin(), points.end());
  double total = 0.0;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    const double mid = 0.5 * (points[i] + points[i + 1]);
    const double F = static_cast<double>(
                         std::count_if(x.begin(), x.end(), [mid](double v) { return v <= mid; })) /
                     x.size();
    const double step = mid >= y ? 1.0 : 0.0;
    total += (F - step) * (F - step) * (points[i + 1] - points[i]);
  }
  return total;
}

/// The same integral by the midpoint rule on a fine grid: a numerical cross-check of the above.
double NumericalIntegralCrps(const std::vector<double>& x, double y, int num_steps) {
  const double lo = std::min(*std::min_element(x.begin(), x.end()), y);
  const double hi = std::max(*std::max_element(x.begin(), x.end()), y);
  const double dz = (hi - lo) / num_steps;
  double total = 0.0;
  for (int i = 0; i < num_steps; ++i) {
    const double z = lo + (i + 0.5) * dz;
    const double F =
        static_cast<double>(std::count_if(x.begin(), x.end(), [z](double v) { return v <= z; })) /
        x.size();
    const double step = z >= y ? 1.0 : 0.0;
    total += (F - step) * (F - step) * dz;
  }
  return total;
}

std::vector<double> RandomValues(int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.3, 0.05);
  std::vector<double> x(m);
  for (double& v : x) v = normal(rng);
  return x;
}

TEST(CrpsTest, SortedFormMatchesDoubleSumAndIntegral) {
  for (const int m : {1, 2, 5, 50, 200}) {
    const std::vector<double> x = RandomValues(m, 17 + m);
    for (const double y : {0.3, 0.25, 0.41, 1.0, -2.0}) {
      const double crps = CalcCrpsEnsemble(x, y);
      EXPECT_NEAR(crps, BruteForceCrps(x, y), kTolerance) << "m = " << m << " y = " << y;
      EXPECT_NEAR(crps, IntegralCrps(x, y), kTolerance) << "m = " << m << " y = " << y;
    }
  }
}

TEST(CrpsTest, MatchesANumericalIntegral) {
  const std::vector<double> x = RandomValues(50, 3);
  const double y = 0.32;
  // Midpoint rule on a step function: error of order (range / steps) per breakpoint.
  EXPECT_NEAR(CalcCrpsEnsemble(x, y), NumericalIntegralCrps(x, y, 400000), 1e-6);
}

TEST(CrpsTest, ClosedForms) {
  // One sample: |x - y|. Identical samples: |x - y|. Two samples a < y < b: the integral is
  // (y - a)/4 + (b - y)/4 = (b - a)/4 wherever y lies between them.
  const std::vector<double> one = {0.7};
  EXPECT_DOUBLE_EQ(CalcCrpsEnsemble(one, 0.2), 0.5);
  const std::vector<double> same(50, 0.1);
  EXPECT_NEAR(CalcCrpsEnsemble(same, 0.1), 0.0, 1e-16);
  EXPECT_NEAR(CalcCrpsEnsemble(same, 0.101), 0.001, 1e-15);
  const std::vector<double> two = {0.0, 1.0};
  EXPECT_DOUBLE_EQ(CalcCrpsEnsemble(two, 0.25), 0.25);
  EXPECT_DOUBLE_EQ(CalcCrpsEnsemble(two, 0.5), 0.25);
  // Both below y = 2: mean |x - y| = 1.5, minus (1/8) 2|0 - 1| = 0.25.
  EXPECT_DOUBLE_EQ(CalcCrpsEnsemble(two, 2.0), 1.25);
}

TEST(CrpsTest, UsesOnlyTheFirstKSamples) {
  const int n = 80, k = 50;
  PositionSamples samples(n, 2, 2);
  PositionTrajectory truth(2, 2);
  std::mt19937 rng(8);
  std::normal_distribution<double> normal(0.0, 0.1);
  for (int s = 0; s < n; ++s) {
    for (int t = 0; t < 2; ++t) {
      for (int j = 0; j < 2; ++j) {
        for (int c = 0; c < 3; ++c) samples(s, t, j, c) = s < k ? normal(rng) : 1e3;
      }
    }
  }
  truth(1, 1, 2) = 0.05;
  const Eigen::MatrixXd crps = CalcCrpsPerCoordinate(samples, truth, k);
  ASSERT_EQ(crps.rows(), 2);
  ASSERT_EQ(crps.cols(), 6);
  for (int t = 0; t < 2; ++t) {
    for (int j = 0; j < 2; ++j) {
      for (int c = 0; c < 3; ++c) {
        std::vector<double> x(k);
        for (int s = 0; s < k; ++s) x[s] = samples(s, t, j, c);
        EXPECT_NEAR(crps(t, 3 * j + c), BruteForceCrps(x, truth(t, j, c)), kTolerance);
      }
    }
  }
  // All N: the far samples now count.
  EXPECT_GT(CalcCrpsPerCoordinate(samples, truth, 0).minCoeff(), 10.0);
  EXPECT_THROW(CalcCrpsPerCoordinate(samples, truth, n + 1), std::invalid_argument);
  EXPECT_THROW(CalcCrpsEnsemble(std::vector<double>{}, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace foresight
