// Tests predictor/src/metrics/kde_nll.cc against a direct evaluation of the Gaussian mixture
// (evaluation.md 7.1), including the jitter path for degenerate samples and the clip.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "foresight/predictor/metrics.h"

namespace foresight {
namespace {

using ::testing::HasSubstr;

constexpr double kJitter = 1e-14;  // m²

/// -log of (1/N) Σ_s N(y; x_s, H), H = N^(-2/7) Σ̂ + jitter I, with the density written out
/// (explicit inverse and determinant, no Cholesky, no log-sum-exp).
double DirectMixtureNll(const Eigen::Matrix3Xd& x, const Eigen::Vector3d& y) {
  const int n = static_cast<int>(x.cols());
  const Eigen::Vector3d mean = x.rowwise().mean();
  const Eigen::Matrix3Xd centred = x.colwise() - mean;
  const Eigen::Matrix3d sigma = centred * centred.transpose() / (n - 1.0);
  const Eigen::Matrix3d H = std::pow(n, -2.0 / 7.0) * sigma + kJitter * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d H_inv = H.inverse();
  const double norm = 1.0 / std::sqrt(std::pow(2.0 * std::numbers::pi, 3) * H.determinant());
  double density = 0.0;
  for (int s = 0; s < n; ++s) {
    const Eigen::Vector3d d = y - x.col(s);
    density += norm * std::exp(-0.5 * d.dot(H_inv * d));
  }
  return -std::log(density / n);
}

Eigen::Matrix3Xd RandomSamples(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Matrix3d A;
  A << 0.05, 0.01, 0.0, 0.0, 0.03, 0.005, 0.01, 0.0, 0.02;  // anisotropic spread [m]
  Eigen::Matrix3Xd x(3, n);
  for (int s = 0; s < n; ++s) {
    const Eigen::Vector3d z(normal(rng), normal(rng), normal(rng));
    x.col(s) = Eigen::Vector3d(0.1, -0.4, 0.2) + A * z;
  }
  return x;
}

TEST(KdeNllTest, MatchesDirectMixtureEvaluation) {
  // n >= 4: a full-rank sample covariance. Fewer samples are singular but for the 1e-14 jitter,
  // where the explicit inverse and determinant of this reference lose every digit (the jitter
  // path is tested below against its closed form).
  for (const int n : {4, 7, 40}) {
    const Eigen::Matrix3Xd x = RandomSamples(n, 11 + n);
    for (const Eigen::Vector3d& y :
         {Eigen::Vector3d(0.1, -0.4, 0.2), Eigen::Vector3d(0.15, -0.38, 0.21),
          Eigen::Vector3d(0.0, -0.5, 0.25)}) {
      const double expected = DirectMixtureNll(x, y);
      EXPECT_NEAR(CalcKdeNll(x, y), expected, 1e-10 * std::max(1.0, std::abs(expected)))
          << "n = " << n;
    }
  }
}

TEST(KdeNllTest, FarTruthIsLargeAndExactThenClippedInWindowSums) {
  // y several kernel widths away: NLL well above 20, where the direct evaluation still works.
  const int n = 5;
  const Eigen::Matrix3Xd x = RandomSamples(n, 3);
  const Eigen::Vector3d y = x.rowwise().mean() + Eigen::Vector3d(0.4, 0.0, 0.0);
  const double expected = DirectMixtureNll(x, y);
  ASSERT_GT(expected, 25.0);
  ASSERT_LT(expected, 600.0);
  EXPECT_NEAR(CalcKdeNll(x, y), expected, 1e-10 * expected);

  // In a window: joint 2 gets that far truth, the others sit on their sample means.
  PositionSamples samples(n, 1, kNumKeptPositions);
  PositionTrajectory truth(1, kNumKeptPositions);
  for (int j = 0; j < kNumKeptPositions; ++j) {
    const Eigen::Matrix3Xd xj = RandomSamples(n, 100 + j);
    for (int s = 0; s < n; ++s) {
      for (int c = 0; c < 3; ++c) samples(s, 0, j, c) = xj(c, s);
    }
    const Eigen::Vector3d yj =
        j == 2 ? Eigen::Vector3d(xj.rowwise().mean() + Eigen::Vector3d(0.4, 0.0, 0.0))
               : Eigen::Vector3d(xj.rowwise().mean());
    for (int c = 0; c < 3; ++c) truth(0, j, c) = yj[c];
  }
  ProbabilisticMetricsOptions options;
  options.compute_crps = options.compute_coverage = options.compute_trajectory = false;
  const ProbabilisticWindowMetrics m = CalcProbabilisticWindowMetrics(samples, truth, options);
  const Eigen::MatrixXd nll = CalcKdeNllPerJoint(samples, truth);
  ASSERT_GT(nll(0, 2), 20.0);
  double sum16 = 0.0, sum14 = 0.0;
  int clipped = 0;
  for (int j = 0; j < kNumKeptPositions; ++j) {
    if (nll(0, j) > 20.0) ++clipped;
    const double v = std::min(nll(0, j), 20.0);
    sum16 += v;
    if (j != 0 && j != 3) sum14 += v;
  }
  EXPECT_EQ(m.num_kde_nll_clipped, clipped);
  EXPECT_NEAR(m.kde_nll_sum16[0], sum16, 1e-12 * std::abs(sum16));
  EXPECT_NEAR(m.kde_nll_sum14[0], sum14, 1e-12 * std::abs(sum14));
  EXPECT_NEAR(m.kde_nll_sum16[0] - m.kde_nll_sum14[0], nll(0, 0) + nll(0, 3), 1e-10);
}

TEST(KdeNllTest, NegativeValuesAreNeverClipped) {
  // Tight samples around the truth give NLL far below 0 (density per m³), which stays.
  PositionSamples samples(4, 1, kNumKeptPositions);
  PositionTrajectory truth(1, kNumKeptPositions);
  for (int s = 0; s < 4; ++s) {
    for (int j = 0; j < kNumKeptPositions; ++j) samples(s, 0, j, s % 3) = 1e-3 * (s + 1);
  }
  ProbabilisticMetricsOptions options;
  options.compute_crps = options.compute_coverage = options.compute_trajectory = false;
  const ProbabilisticWindowMetrics m = CalcProbabilisticWindowMetrics(samples, truth, options);
  const Eigen::MatrixXd nll = CalcKdeNllPerJoint(samples, truth);
  EXPECT_LT(nll.maxCoeff(), -10.0);
  EXPECT_NEAR(m.kde_nll_sum16[0], nll.sum(), 1e-10 * std::abs(nll.sum()));
  EXPECT_EQ(m.num_kde_nll_clipped, 0);
}

TEST(KdeNllTest, IdenticalSamplesGiveTheJitterClosedForm) {
  // Σ̂ = 0, so H = 1e-14 I and every kernel is centred on y: 1.5 ln(2π 1e-14).
  Eigen::Matrix3Xd x(3, 200);
  x.colwise() = Eigen::Vector3d(-0.132949, 0.0, 0.0);
  const double closed_form = 1.5 * std::log(2.0 * std::numbers::pi * kJitter);
  EXPECT_NEAR(CalcKdeNll(x, Eigen::Vector3d(-0.132949, 0.0, 0.0)), closed_form, 1e-12);
  EXPECT_NEAR(closed_form, -45.59747135326094, 1e-12);
  // 1 µm away in x: + (1e-6)² / (2 1e-14) = +50 exactly in exact arithmetic.
  EXPECT_NEAR(CalcKdeNll(x, Eigen::Vector3d(-0.132948, 0.0, 0.0)), closed_form + 50.0, 1e-6);
}

TEST(KdeNllTest, PlanarSamplesUseTheJitterInTheMissingDirection) {
  // z identical (exactly representable, so the deviations are exactly 0): H is block diagonal
  // with H_zz = 1e-14, and the direct inverse is accurate.
  Eigen::Matrix3Xd x = RandomSamples(30, 5);
  x.row(2).setConstant(0.25);
  const Eigen::Vector3d y(0.12, -0.41, 0.25);
  const double expected = DirectMixtureNll(x, y);
  EXPECT_NEAR(CalcKdeNll(x, y), expected, 1e-9 * std::abs(expected));
  // The z factor contributes ½ ln(2π 1e-14) to the NLL (y on the plane): compare with the 2-D KDE.
  const Eigen::Matrix2Xd xy = x.topRows<2>();
  const Eigen::Vector2d mean = xy.rowwise().mean();
  const Eigen::Matrix2Xd centred = xy.colwise() - mean;
  const Eigen::Matrix2d H2 = std::pow(30.0, -2.0 / 7.0) * centred * centred.transpose() / 29.0 +
                             kJitter * Eigen::Matrix2d::Identity();
  double density = 0.0;
  for (int s = 0; s < 30; ++s) {
    const Eigen::Vector2d d = y.head<2>() - xy.col(s);
    density += std::exp(-0.5 * d.dot(H2.inverse() * d)) /
               (2.0 * std::numbers::pi * std::sqrt(H2.determinant()));
  }
  const double nll_2d = -std::log(density / 30.0);
  EXPECT_NEAR(CalcKdeNll(x, y), nll_2d + 0.5 * std::log(2.0 * std::numbers::pi * kJitter), 1e-9);
}

TEST(KdeNllTest, InvariantToACommonRigidMotion) {
  const Eigen::Matrix3Xd x = RandomSamples(50, 9);
  const Eigen::Vector3d y(0.13, -0.42, 0.19);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, -0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d shift(0.3, 1.2, -0.7);
  const Eigen::Matrix3Xd x2 = (R * x).colwise() + shift;
  EXPECT_NEAR(CalcKdeNll(x2, R * y + shift), CalcKdeNll(x, y), 1e-10);
}

TEST(KdeNllTest, PerJointMatchesSingleKdes) {
  const int n = 20, num_frames = 2, num_joints = 3;
  PositionSamples samples(n, num_frames, num_joints);
  PositionTrajectory truth(num_frames, num_joints);
  std::mt19937 rng(4);
  std::normal_distribution<double> normal(0.0, 0.1);
  for (std::size_t i = 0; i < samples.size(); ++i) samples.data()[i] = normal(rng);
  for (std::size_t i = 0; i < truth.size(); ++i) truth.data()[i] = normal(rng);
  const Eigen::MatrixXd nll = CalcKdeNllPerJoint(samples, truth);
  for (int t = 0; t < num_frames; ++t) {
    for (int j = 0; j < num_joints; ++j) {
      Eigen::Matrix3Xd x(3, n);
      for (int s = 0; s < n; ++s) {
        for (int c = 0; c < 3; ++c) x(c, s) = samples(s, t, j, c);
      }
      const Eigen::Vector3d y(truth(t, j, 0), truth(t, j, 1), truth(t, j, 2));
      EXPECT_DOUBLE_EQ(nll(t, j), CalcKdeNll(x, y));
      EXPECT_NEAR(nll(t, j), DirectMixtureNll(x, y), 1e-10 * std::max(1.0, std::abs(nll(t, j))));
    }
  }
}

TEST(KdeNllTest, RejectsBadInput) {
  EXPECT_THROW(CalcKdeNll(Eigen::Matrix3Xd::Zero(3, 1), Eigen::Vector3d::Zero()),
               std::invalid_argument);
  EXPECT_THROW(CalcKdeNll(Eigen::Matrix3Xd::Zero(3, 4), Eigen::Vector3d::Zero(), 0.0),
               std::invalid_argument);
  EXPECT_THROW(CalcKdeNllPerJoint(PositionSamples(5, 2, 3), PositionTrajectory(3, 3)),
               std::invalid_argument);
  KdeNllOptions options;
  std::string error;
  EXPECT_TRUE(options.IsValid(&error));
  options.jitter = -1.0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("KdeNllOptions::jitter"));
}

}  // namespace
}  // namespace foresight
