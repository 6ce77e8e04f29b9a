// Tests predictor/src/metrics/probabilistic.cc: the all-metrics window function against the
// per-metric primitives, the parallel batch against the serial path, and the accumulator's
// plain means over windows, per-group means and its independence of merge order.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/metrics.h"

namespace foresight {
namespace {

using testing::CompareMatrices;
using ::testing::HasSubstr;

/// A window of random-walk samples around a random truth, hips (positions 0, 3) fixed and equal
/// to the truth, as with the identity root.
void MakeWindow(unsigned seed, int n, int num_frames, PositionSamples* samples,
                PositionTrajectory* truth) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  *samples = PositionSamples(n, num_frames, kNumKeptPositions);
  *truth = PositionTrajectory(num_frames, kNumKeptPositions);
  for (int t = 0; t < num_frames; ++t) {
    for (int j = 0; j < kNumKeptPositions; ++j) {
      for (int c = 0; c < 3; ++c) (*truth)(t, j, c) = 0.2 * normal(rng) + 0.01 * t;
    }
  }
  for (int s = 0; s < n; ++s) {
    for (int j = 0; j < kNumKeptPositions; ++j) {
      const bool hip = j == 0 || j == 3;
      for (int c = 0; c < 3; ++c) {
        double walk = 0.0;
        for (int t = 0; t < num_frames; ++t) {
          walk += 0.02 * normal(rng);
          (*samples)(s, t, j, c) = (*truth)(t, j, c) + (hip ? 0.0 : walk + 0.01);
        }
      }
    }
  }
}

ProbabilisticMetricsOptions SmallOptions() {
  ProbabilisticMetricsOptions options;
  options.crps_num_samples = 10;
  options.trajectory.num_samples = 10;
  options.horizons_frames = {3, 6};
  return options;
}

TEST(ProbabilisticWindowTest, AgreesWithThePrimitives) {
  PositionSamples samples;
  PositionTrajectory truth;
  MakeWindow(1, 40, 6, &samples, &truth);
  const ProbabilisticMetricsOptions options = SmallOptions();
  const ProbabilisticWindowMetrics m = CalcProbabilisticWindowMetrics(samples, truth, options);

  const Eigen::MatrixXd nll = CalcKdeNllPerJoint(samples, truth).cwiseMin(20.0);
  const Eigen::MatrixXd crps = CalcCrpsPerCoordinate(samples, truth, 10);
  for (int t = 0; t < 6; ++t) {
    const double hips = nll(t, 0) + nll(t, 3);
    EXPECT_NEAR(m.kde_nll_sum16[t], nll.row(t).sum(), 1e-10);
    EXPECT_NEAR(m.kde_nll_sum14[t], nll.row(t).sum() - hips, 1e-10);
    EXPECT_NEAR(hips, 2.0 * 1.5 * std::log(2.0 * std::numbers::pi * 1e-14),
                1e-9);  // degenerate hips
    const double crps_hips = crps.row(t).segment(0, 3).sum() + crps.row(t).segment(9, 3).sum();
    EXPECT_NEAR(crps_hips, 0.0, 1e-15);
    EXPECT_NEAR(m.crps16[t], crps.row(t).mean(), 1e-15);
    EXPECT_NEAR(m.crps14[t], (crps.row(t).sum() - crps_hips) / 42.0, 1e-15);
    EXPECT_NEAR(m.crps32[t], crps.row(t).sum() / 96.0, 1e-15);
  }
  for (int l = 0; l < 3; ++l) {
    const Eigen::MatrixXd covered =
        CalcCoverageIndicators(samples, truth, options.coverage_levels[l]).cast<double>();
    for (int t = 0; t < 6; ++t) {
      const double hips = covered.row(t).segment(0, 3).sum() + covered.row(t).segment(9, 3).sum();
      EXPECT_EQ(hips, 6.0) << "hips are always covered";
      EXPECT_DOUBLE_EQ(m.coverage16(t, l), covered.row(t).sum() / 48.0);
      EXPECT_DOUBLE_EQ(m.coverage14(t, l), (covered.row(t).sum() - hips) / 42.0);
    }
  }
  ASSERT_EQ(m.trajectory.size(), 2u);
  for (int h = 0; h < 2; ++h) {
    TrajectoryMetricsOptions raw = options.trajectory;
    raw.upsample = false;
    const TrajectoryMetrics r =
        CalcTrajectoryMetrics(samples, truth, options.horizons_frames[h], raw);
    const TrajectoryMetrics u =
        CalcTrajectoryMetrics(samples, truth, options.horizons_frames[h], options.trajectory);
    EXPECT_EQ(m.trajectory[h].ade, r.ade);
    EXPECT_EQ(m.trajectory[h].fde, r.fde);
    EXPECT_EQ(m.trajectory[h].apd, r.apd);
    EXPECT_EQ(m.trajectory_upsampled[h].ade, u.ade);
    EXPECT_EQ(m.trajectory_upsampled[h].apd, u.apd);
    EXPECT_EQ(&m.SelectedTrajectory(true), &m.trajectory_upsampled);
  }
}

TEST(ProbabilisticWindowTest, SingleSampleBaselineOptions) {
  // Zero velocity: one sample, no KDE; CRPS of one sample is |x - y|, ADE = FDE-type errors,
  // APD = 0.
  PositionSamples samples;
  PositionTrajectory truth;
  MakeWindow(2, 1, 4, &samples, &truth);
  ProbabilisticMetricsOptions options;
  options.compute_kde_nll = false;
  options.crps_num_samples = 1;
  options.trajectory.num_samples = 1;
  options.horizons_frames = {4};
  const ProbabilisticWindowMetrics m = CalcProbabilisticWindowMetrics(samples, truth, options);
  EXPECT_EQ(m.kde_nll_sum16.size(), 0);
  double abs_sum = 0.0;
  for (int j = 0; j < kNumKeptPositions; ++j) {
    for (int c = 0; c < 3; ++c) abs_sum += std::abs(samples(0, 2, j, c) - truth(2, j, c));
  }
  EXPECT_NEAR(m.crps16[2], abs_sum / 48.0, 1e-15);
  EXPECT_EQ(m.trajectory[0].apd, 0.0);
  options.compute_kde_nll = true;
  EXPECT_THROW(CalcProbabilisticWindowMetrics(samples, truth, options), std::invalid_argument);
}

TEST(ProbabilisticWindowTest, RejectsBadOptionsAndShapes) {
  PositionSamples samples;
  PositionTrajectory truth;
  MakeWindow(3, 20, 4, &samples, &truth);
  ProbabilisticMetricsOptions options = SmallOptions();
  std::string error;
  EXPECT_TRUE(options.IsValid(&error)) << error;
  options.coverage_levels = {0.5, 1.0};
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("coverage_levels"));
  options = SmallOptions();
  options.horizons_frames = {0};
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("horizons_frames"));
  options = SmallOptions();
  options.crps_num_samples = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("crps_num_samples"));
  options = SmallOptions();
  options.horizons_frames = {5};  // T = 4
  EXPECT_THROW(CalcProbabilisticWindowMetrics(samples, truth, options), std::invalid_argument);
  options = SmallOptions();
  options.crps_num_samples = 21;
  EXPECT_THROW(CalcProbabilisticWindowMetrics(samples, truth, options), std::invalid_argument);
  EXPECT_THROW(CalcProbabilisticWindowMetrics(samples, PositionTrajectory(4, 15), SmallOptions()),
               std::invalid_argument);
  EXPECT_THROW(PositionSamples(2, 2, 2, std::vector<double>(23)), std::invalid_argument);
  EXPECT_THROW(PositionTrajectory(2, 2, std::vector<double>(11)), std::invalid_argument);
}

TEST(ProbabilisticBatchTest, EqualsTheSerialResultBitForBit) {
  std::vector<PositionSamples> samples(5);
  std::vector<PositionTrajectory> truths(5);
  for (int w = 0; w < 5; ++w) MakeWindow(10 + w, 30, 6, &samples[w], &truths[w]);
  const std::vector<ProbabilisticWindowMetrics> batch =
      CalcProbabilisticWindowMetricsBatch(samples, truths, SmallOptions());
  ASSERT_EQ(batch.size(), 5u);
  for (int w = 0; w < 5; ++w) {
    const ProbabilisticWindowMetrics serial =
        CalcProbabilisticWindowMetrics(samples[w], truths[w], SmallOptions());
    EXPECT_EQ(batch[w].kde_nll_sum16, serial.kde_nll_sum16);
    EXPECT_EQ(batch[w].crps16, serial.crps16);
    EXPECT_EQ(batch[w].coverage14, serial.coverage14);
    EXPECT_EQ(batch[w].trajectory_upsampled[1].apd, serial.trajectory_upsampled[1].apd);
  }
  truths.pop_back();
  EXPECT_THROW(CalcProbabilisticWindowMetricsBatch(samples, truths, SmallOptions()),
               std::invalid_argument);
}

class AccumulatorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (int w = 0; w < 12; ++w) {
      PositionSamples samples;
      PositionTrajectory truth;
      MakeWindow(100 + w, 25, 6, &samples, &truth);
      metrics_.push_back(CalcProbabilisticWindowMetrics(samples, truth, SmallOptions()));
    }
  }
  static std::string Group(int w) { return w < 4 ? "eating" : "walking"; }
  std::vector<ProbabilisticWindowMetrics> metrics_;
};

TEST_F(AccumulatorTest, PlainMeansOverWindowsAndPerGroup) {
  ProbabilisticMetricsAccumulator acc(SmallOptions());
  for (int w = 0; w < 12; ++w) acc.Add(w, Group(w), metrics_[w]);
  const ProbabilisticMetricsSummary s = acc.Finalize();
  EXPECT_EQ(s.all.num_windows, 12);
  Eigen::VectorXd nll = Eigen::VectorXd::Zero(6), eating = Eigen::VectorXd::Zero(6);
  double apd = 0.0;
  int clipped = 0;
  for (int w = 0; w < 12; ++w) {
    nll += metrics_[w].kde_nll_sum16 / 12.0;
    if (w < 4) eating += metrics_[w].crps14 / 4.0;
    apd += metrics_[w].trajectory_upsampled[0].apd / 12.0;
    clipped += metrics_[w].num_kde_nll_clipped;
  }
  EXPECT_TRUE(CompareMatrices(s.all.mean.kde_nll_sum16, nll, 1e-10));
  EXPECT_NEAR(s.all.mean.trajectory_upsampled[0].apd, apd, 1e-14);
  EXPECT_EQ(s.all.mean.num_kde_nll_clipped, clipped);
  ASSERT_EQ(s.group.size(), 2u);
  EXPECT_EQ(s.group.at("eating").num_windows, 4);
  EXPECT_EQ(s.group.at("walking").num_windows, 8);
  EXPECT_TRUE(CompareMatrices(s.group.at("eating").mean.crps14, eating, 1e-15));
}

TEST_F(AccumulatorTest, MergeOrderDoesNotChangeTheBits) {
  ProbabilisticMetricsAccumulator serial(SmallOptions());
  for (int w = 0; w < 12; ++w) serial.Add(w, Group(w), metrics_[w]);
  // Three "threads" that got windows in a scrambled order, merged in yet another order.
  ProbabilisticMetricsAccumulator a(SmallOptions()), b(SmallOptions()), c(SmallOptions());
  for (const int w : {7, 2, 11, 0}) a.Add(w, Group(w), metrics_[w]);
  for (const int w : {5, 9, 1, 3}) b.Add(w, Group(w), metrics_[w]);
  for (const int w : {10, 4, 8, 6}) c.Add(w, Group(w), metrics_[w]);
  ProbabilisticMetricsAccumulator merged(SmallOptions());
  merged.Merge(c);
  merged.Merge(a);
  merged.Merge(b);
  const ProbabilisticMetricsSummary x = serial.Finalize(), y = merged.Finalize();
  EXPECT_EQ(x.all.mean.kde_nll_sum16, y.all.mean.kde_nll_sum16);
  EXPECT_EQ(x.all.mean.kde_nll_sum14, y.all.mean.kde_nll_sum14);
  EXPECT_EQ(x.all.mean.crps16, y.all.mean.crps16);
  EXPECT_EQ(x.all.mean.crps32, y.all.mean.crps32);
  EXPECT_EQ(x.all.mean.coverage16, y.all.mean.coverage16);
  for (int h = 0; h < 2; ++h) {
    EXPECT_EQ(x.all.mean.trajectory[h].ade, y.all.mean.trajectory[h].ade);
    EXPECT_EQ(x.all.mean.trajectory_upsampled[h].apd, y.all.mean.trajectory_upsampled[h].apd);
  }
  EXPECT_EQ(x.group.at("walking").mean.crps16, y.group.at("walking").mean.crps16);
}

TEST_F(AccumulatorTest, RejectsDuplicatesMismatchesAndEmptiness) {
  ProbabilisticMetricsAccumulator acc(SmallOptions());
  EXPECT_THROW(acc.Finalize(), std::invalid_argument);
  acc.Add(0, "a", metrics_[0]);
  EXPECT_THROW(acc.Add(-1, "a", metrics_[1]), std::invalid_argument);
  ProbabilisticWindowMetrics other = metrics_[1];
  other.crps16.resize(3);
  EXPECT_THROW(acc.Add(1, "a", other), std::invalid_argument);
  acc.Add(0, "a", metrics_[1]);
  EXPECT_THROW(acc.Finalize(), std::invalid_argument);
}

TEST(AccumulatorAddWindowTest, ComputesWithItsOptions) {
  PositionSamples samples;
  PositionTrajectory truth;
  MakeWindow(42, 20, 6, &samples, &truth);
  ProbabilisticMetricsAccumulator acc(SmallOptions());
  acc.AddWindow(3, "walking", samples, truth);
  const ProbabilisticMetricsSummary s = acc.Finalize();
  EXPECT_EQ(s.all.mean.crps16,
            CalcProbabilisticWindowMetrics(samples, truth, SmallOptions()).crps16);
}

}  // namespace
}  // namespace foresight
