// Tests predictor/src/metrics/trajectory.cc: best-of-K ADE, FDE and APD on hand-built
// trajectories, and HT's x2 upsampling (evaluation.md 7.5).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/metrics.h"

namespace foresight {
namespace {

using testing::CompareMatrices;

constexpr double kTolerance = 1e-14;  // m

TrajectoryMetricsOptions Raw(int num_samples) {
  TrajectoryMetricsOptions options;
  options.num_samples = num_samples;
  options.upsample = false;
  return options;
}

/// One joint, two frames, truth at the origin, three samples given as per-frame offsets.
struct HandBuilt {
  HandBuilt() : samples(3, 2, 1), truth(2, 1) {
    const double offsets[3][2][3] = {
        {{3, 4, 0}, {3, 4, 0}},     // |.| = 5, 5: mean 5, final 5
        {{1, 0, 0}, {0, 0, 2}},     // 1, 2: mean 1.5 (best ADE), final 2
        {{10, 0, 0}, {0.5, 0, 0}},  // 10, 0.5: mean 5.25, final 0.5 (best FDE)
    };
    for (int s = 0; s < 3; ++s) {
      for (int t = 0; t < 2; ++t) {
        for (int c = 0; c < 3; ++c) samples(s, t, 0, c) = offsets[s][t][c];
      }
    }
  }
  PositionSamples samples;
  PositionTrajectory truth;
};

TEST(TrajectoryMetricsTest, HandBuiltBestOfKWithSeparateMinima) {
  const HandBuilt h;
  const TrajectoryMetrics m = CalcTrajectoryMetrics(h.samples, h.truth, 2, Raw(3));
  EXPECT_NEAR(m.ade, 1.5, kTolerance);
  EXPECT_NEAR(m.fde, 0.5, kTolerance);
  // Flattened 6-vectors: d01 = |(2,4,0, 3,4,-2)| = sqrt(49), d02 = |(-7,4,0, 2.5,4,0)| =
  // sqrt(87.25), d12 = |(-9,0,0, -0.5,0,2)| = sqrt(85.25).
  EXPECT_NEAR(m.apd, (7.0 + std::sqrt(87.25) + std::sqrt(85.25)) / 3.0, kTolerance);

  // Horizon 1: only the first frame; ADE = FDE = min(5, 1, 10).
  const TrajectoryMetrics m1 = CalcTrajectoryMetrics(h.samples, h.truth, 1, Raw(3));
  EXPECT_NEAR(m1.ade, 1.0, kTolerance);
  EXPECT_NEAR(m1.fde, 1.0, kTolerance);
  EXPECT_NEAR(m1.apd, (std::sqrt(20.0) + std::sqrt(65.0) + 9.0) / 3.0, kTolerance);

  // K = 2 leaves out sample 2.
  const TrajectoryMetrics m2 = CalcTrajectoryMetrics(h.samples, h.truth, 2, Raw(2));
  EXPECT_NEAR(m2.ade, 1.5, kTolerance);
  EXPECT_NEAR(m2.fde, 2.0, kTolerance);
  EXPECT_NEAR(m2.apd, 7.0, kTolerance);
  // K = 1: no pairs, APD = 0 (the zero-velocity baseline's case).
  EXPECT_EQ(CalcTrajectoryMetrics(h.samples, h.truth, 2, Raw(1)).apd, 0.0);
}

TEST(TrajectoryMetricsTest, UpsampledMetricsOnHandBuiltTrajectories) {
  const HandBuilt h;
  TrajectoryMetricsOptions up;
  up.num_samples = 3;
  const TrajectoryMetrics m = CalcTrajectoryMetrics(h.samples, h.truth, 2, up);
  // T = 2 -> 4 frames at positions 0, 1/3, 2/3, 1: sample 1's offsets are (1 - a, 0, 2a), so
  // the frame errors are sqrt((1 - a)² + 4a²).
  double ade1 = 0.0;
  for (const double a : {0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0}) {
    ade1 += std::sqrt((1 - a) * (1 - a) + 4 * a * a) / 4.0;
  }
  EXPECT_NEAR(m.ade, ade1, kTolerance);
  EXPECT_NEAR(m.fde, 0.5, kTolerance);  // never upsampled
}

TEST(TrajectoryMetricsTest, ConstantOffsetsScaleApdBySqrtTwoAndKeepAde) {
  // Each sample = truth + a constant offset: upsampling doubles the frames, so the flattened
  // distances grow by sqrt(2) while per-frame errors stay.
  std::mt19937 rng(6);
  std::normal_distribution<double> normal(0.0, 0.1);
  const int n = 5, num_frames = 6, num_joints = 4;
  PositionSamples samples(n, num_frames, num_joints);
  PositionTrajectory truth(num_frames, num_joints);
  for (std::size_t i = 0; i < truth.size(); ++i) truth.data()[i] = normal(rng);
  for (int s = 0; s < n; ++s) {
    std::vector<double> offset(num_joints * 3);
    for (double& o : offset) o = normal(rng);
    for (int t = 0; t < num_frames; ++t) {
      for (int k = 0; k < num_joints * 3; ++k) {
        samples.sample(s)[t * num_joints * 3 + k] =
            truth.data()[t * num_joints * 3 + k] + offset[k];
      }
    }
  }
  TrajectoryMetricsOptions up;
  up.num_samples = n;
  const TrajectoryMetrics raw = CalcTrajectoryMetrics(samples, truth, num_frames, Raw(n));
  const TrajectoryMetrics upsampled = CalcTrajectoryMetrics(samples, truth, num_frames, up);
  EXPECT_NEAR(upsampled.apd, std::sqrt(2.0) * raw.apd, 1e-12);
  EXPECT_NEAR(upsampled.ade, raw.ade, 1e-12);
  EXPECT_EQ(upsampled.fde, raw.fde);
}

TEST(UpsampleTrajectoryTest, AlignCornersPositions) {
  // T = 3 -> 6 frames read at k * 2/5: 0, 0.4, 0.8, 1.2, 1.6, 2.
  Eigen::MatrixXd x(3, 2);
  x << 0.0, 1.0, 1.0, 1.0, 4.0, -1.0;
  Eigen::MatrixXd expected(6, 2);
  expected << 0.0, 1.0, 0.4, 1.0, 0.8, 1.0, 1.6, 0.6, 2.8, -0.2, 4.0, -1.0;
  EXPECT_TRUE(CompareMatrices(UpsampleTrajectory(x), expected, 1e-14));
  // T = 1 repeats the frame.
  Eigen::MatrixXd one(1, 3);
  one << 1.0, 2.0, 3.0;
  Eigen::MatrixXd two(2, 3);
  two << 1.0, 2.0, 3.0, 1.0, 2.0, 3.0;
  EXPECT_TRUE(CompareMatrices(UpsampleTrajectory(one), two, 0.0));
  EXPECT_THROW(UpsampleTrajectory(Eigen::MatrixXd(0, 3)), std::invalid_argument);
}

TEST(TrajectoryMetricsTest, RejectsBadInput) {
  const HandBuilt h;
  EXPECT_THROW(CalcTrajectoryMetrics(h.samples, h.truth, 3, Raw(3)), std::invalid_argument);
  EXPECT_THROW(CalcTrajectoryMetrics(h.samples, h.truth, 0, Raw(3)), std::invalid_argument);
  EXPECT_THROW(CalcTrajectoryMetrics(h.samples, h.truth, 2, Raw(4)), std::invalid_argument);
  EXPECT_THROW(CalcTrajectoryMetrics(h.samples, h.truth, 2, Raw(0)), std::invalid_argument);
}

}  // namespace
}  // namespace foresight
