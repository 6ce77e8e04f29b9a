// Tests predictor/src/metrics/coverage.cc: numpy's linear quantiles on hand-computed cases,
// central-interval coverage on samples with known quantiles (inclusive bounds), and the O(N)
// indicator path against the plain comparison of computed quantiles, ties included.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "foresight/predictor/metrics.h"

namespace foresight {
namespace {

TEST(QuantileTest, NumpyLinearValues) {
  // np.quantile([1, 2, 3, 4], q) = 1 + 3q; np.quantile([10, 20, 30], 0.975) = 29.5.
  const std::vector<double> four = {4.0, 1.0, 3.0, 2.0};
  EXPECT_DOUBLE_EQ(CalcQuantile(four, 0.25), 1.75);
  EXPECT_DOUBLE_EQ(CalcQuantile(four, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(CalcQuantile(four, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(CalcQuantile(four, 1.0), 4.0);
  const std::vector<double> three = {30.0, 10.0, 20.0};
  EXPECT_DOUBLE_EQ(CalcQuantile(three, 0.975), 29.5);
  EXPECT_DOUBLE_EQ(CalcQuantile(three, 0.025), 10.5);
  const std::vector<double> one = {7.0};
  EXPECT_DOUBLE_EQ(CalcQuantile(one, 0.3), 7.0);
  EXPECT_THROW(CalcQuantile(one, 1.5), std::invalid_argument);
  EXPECT_THROW(CalcQuantile(std::vector<double>{}, 0.5), std::invalid_argument);
}

TEST(QuantileTest, MatchesSortedInterpolationOnRandomData) {
  std::mt19937 rng(2);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> x(1000);
  for (double& v : x) v = normal(rng);
  std::vector<double> sorted = x;
  std::sort(sorted.begin(), sorted.end());
  for (const double q : {0.025, 0.1, 0.25, 0.5, 0.75, 0.9, 0.975}) {
    const double h = 999.0 * q;
    const int i = static_cast<int>(std::floor(h));
    const double expected = sorted[i] + (h - i) * (sorted[i + 1] - sorted[i]);
    EXPECT_NEAR(CalcQuantile(x, q), expected, 1e-15) << "q = " << q;
  }
}

/// N = 201 samples with values s/200 (shuffled) in every coordinate: the type-7 quantile at q is
/// exactly q wherever 200q is an integer (0.025, 0.1, 0.25, 0.75, 0.9, 0.975 all are).
PositionSamples UniformGridSamples(int num_frames, int num_joints) {
  const int n = 201;
  std::vector<int> order(n);
  for (int s = 0; s < n; ++s) order[s] = s;
  std::mt19937 rng(5);
  PositionSamples samples(n, num_frames, num_joints);
  for (int t = 0; t < num_frames; ++t) {
    for (int j = 0; j < num_joints; ++j) {
      for (int c = 0; c < 3; ++c) {
        std::shuffle(order.begin(), order.end(), rng);
        for (int s = 0; s < n; ++s) samples(s, t, j, c) = order[s] / 200.0;
      }
    }
  }
  return samples;
}

TEST(CoverageTest, KnownQuantilesAndInclusiveBounds) {
  const PositionSamples samples = UniformGridSamples(1, 2);
  const Eigen::MatrixXd q25 = CalcSampleQuantiles(samples, 0.25);
  EXPECT_TRUE((q25.array() == 0.25).all());
  EXPECT_LT((CalcSampleQuantiles(samples, 0.975).array() - 0.975).abs().maxCoeff(), 1e-15);

  // Truth per coordinate, with the expected indicator at 50 / 80 / 95 %: the bounds are
  // [0.25, 0.75] (exact in floating point, so y on them tests the inclusive comparison),
  // [0.1, 0.9] and [0.025, 0.975] (whose probabilities (1 -+ level)/2 are not exact: no y there).
  const std::vector<double> y = {0.25, 0.245, 0.75, 0.899, 0.974, 0.99};
  const std::vector<std::vector<int>> expected = {
      {1, 0, 1, 0, 0, 0},  // 50 %
      {1, 1, 1, 1, 0, 0},  // 80 %
      {1, 1, 1, 1, 1, 0},  // 95 %
  };
  PositionTrajectory truth(1, 2);
  for (int k = 0; k < 6; ++k) truth.data()[k] = y[k];
  const std::vector<double> levels = {0.5, 0.8, 0.95};
  for (int l = 0; l < 3; ++l) {
    const Eigen::MatrixXi covered = CalcCoverageIndicators(samples, truth, levels[l]);
    for (int k = 0; k < 6; ++k) {
      EXPECT_EQ(covered(0, k), expected[l][k]) << "level " << levels[l] << " y = " << y[k];
    }
  }
}

TEST(CoverageTest, IdenticalSamplesEqualToTheTruthAreCovered) {
  PositionSamples samples(50, 1, 1);
  PositionTrajectory truth(1, 1);
  for (int s = 0; s < 50; ++s) samples(s, 0, 0, 0) = -0.132949;
  truth(0, 0, 0) = -0.132949;
  truth(0, 0, 1) = 1e-3;  // y, z: samples 0, truth above: not covered
  const Eigen::MatrixXi covered = CalcCoverageIndicators(samples, truth, 0.95);
  EXPECT_EQ(covered(0, 0), 1);
  EXPECT_EQ(covered(0, 1), 0);
  EXPECT_EQ(covered(0, 2), 1);
}

TEST(CoverageTest, FastIndicatorsEqualTheComparisonOfComputedQuantiles) {
  // Values on a coarse grid make ties, and truths drawn from the same grid land exactly on
  // order statistics and between the two that bracket a bound: every branch of the fast path.
  std::mt19937 rng(13);
  std::uniform_int_distribution<int> grid(0, 12);
  for (const int n : {1, 2, 3, 10, 40, 1000}) {
    PositionSamples samples(n, 3, 4);
    PositionTrajectory truth(3, 4);
    for (std::size_t i = 0; i < samples.size(); ++i) samples.data()[i] = 0.01 * grid(rng);
    for (std::size_t i = 0; i < truth.size(); ++i)
      truth.data()[i] = 0.01 * grid(rng) - 0.0005 * (i % 3);
    for (const double level : {0.5, 0.8, 0.95}) {
      const Eigen::MatrixXd lo = CalcSampleQuantiles(samples, (1.0 - level) / 2.0);
      const Eigen::MatrixXd hi = CalcSampleQuantiles(samples, (1.0 + level) / 2.0);
      const Eigen::MatrixXi covered = CalcCoverageIndicators(samples, truth, level);
      for (int t = 0; t < 3; ++t) {
        for (int k = 0; k < 12; ++k) {
          const double y = truth.data()[t * 12 + k];
          EXPECT_EQ(covered(t, k), (lo(t, k) <= y && y <= hi(t, k)) ? 1 : 0)
              << "n = " << n << " level " << level << " t = " << t << " k = " << k;
        }
      }
    }
  }
}

TEST(CoverageTest, GaussianSamplesCoverNearNominal) {
  // Truth from the same law as 1000 samples: the coverage fraction over many coordinates is
  // close to the level (binomial standard error about 0.01 for 2400 coordinates).
  std::mt19937 rng(21);
  std::normal_distribution<double> normal(0.0, 1.0);
  PositionSamples samples(1000, 50, 16);
  PositionTrajectory truth(50, 16);
  for (std::size_t i = 0; i < samples.size(); ++i) samples.data()[i] = normal(rng);
  for (std::size_t i = 0; i < truth.size(); ++i) truth.data()[i] = normal(rng);
  for (const double level : {0.5, 0.8, 0.95}) {
    const double fraction = CalcCoverageIndicators(samples, truth, level).cast<double>().mean();
    EXPECT_NEAR(fraction, level, 0.04) << "level " << level;
  }
}

TEST(CoverageTest, RejectsBadLevels) {
  const PositionSamples samples(3, 1, 1);
  const PositionTrajectory truth(1, 1);
  EXPECT_THROW(CalcCoverageIndicators(samples, truth, 1.0), std::invalid_argument);
  EXPECT_THROW(CalcCoverageIndicators(samples, truth, 0.0), std::invalid_argument);
  EXPECT_THROW(CalcCoverageIndicators(samples, PositionTrajectory(2, 1), 0.5),
               std::invalid_argument);
}

}  // namespace
}  // namespace foresight
