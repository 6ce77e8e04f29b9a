// Tests predictor/src/metrics/mean_angle_error.cc: the SO(3) chordal mean on rotations with a
// known mean, the angle wrap at +-pi, and the Euler mean angle error of evaluation.md 7.4 against
// an independent evaluation of the spec's formulas; the MAE accumulator's per-action means.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/metrics.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {
namespace {

using testing::CompareMatrices;
constexpr double kPi = std::numbers::pi;

Eigen::Matrix3d Rot(double angle, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

Eigen::Matrix3d RandomRotation(std::mt19937* rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Quaterniond q(normal(*rng), normal(*rng), normal(*rng), normal(*rng));
  return q.normalized().toRotationMatrix();
}

/// evaluation.md section 2, written out: (alpha, beta, gamma) = (atan2(R10, R00), -asin(R20),
/// atan2(R21, R22)).
Eigen::Vector3d SpecEulerZyx(const Eigen::Matrix3d& R) {
  return {std::atan2(R(1, 0), R(0, 0)), -std::asin(R(2, 0)), std::atan2(R(2, 1), R(2, 2))};
}

/// Python's ((a + pi) % (2 pi)) - pi, with % as a - b floor(a / b).
double PythonWrap(double a) {
  const double b = 2.0 * kPi;
  const double x = a + kPi;
  return x - b * std::floor(x / b) - kPi;
}

TEST(WrapAngleTest, AtPlusMinusPiAndBeyond) {
  EXPECT_DOUBLE_EQ(WrapAngle(kPi), -kPi);  // +pi maps to -pi: the interval is [-pi, pi)
  EXPECT_DOUBLE_EQ(WrapAngle(-kPi), -kPi);
  EXPECT_DOUBLE_EQ(WrapAngle(0.0), 0.0);
  EXPECT_NEAR(WrapAngle(0.1), 0.1, 1e-15);
  EXPECT_NEAR(WrapAngle(-0.1), -0.1, 1e-15);
  EXPECT_NEAR(WrapAngle(1.5 * kPi), -0.5 * kPi, 1e-15);
  EXPECT_NEAR(WrapAngle(-1.5 * kPi), 0.5 * kPi, 1e-15);
  EXPECT_NEAR(WrapAngle(2.0 * kPi + 0.1), 0.1, 1e-14);
  EXPECT_NEAR(WrapAngle(-6.0 * kPi - 0.1), -0.1, 1e-14);
  EXPECT_NEAR(WrapAngle(kPi - 1e-9), kPi - 1e-9, 1e-15);
  EXPECT_NEAR(WrapAngle(-kPi + 1e-9), -kPi + 1e-9, 1e-15);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> angle(-20.0, 20.0);
  for (int i = 0; i < 1000; ++i) {
    const double a = angle(rng);
    EXPECT_NEAR(WrapAngle(a), PythonWrap(a), 1e-13) << a;
    EXPECT_GE(WrapAngle(a), -kPi);
    EXPECT_LT(WrapAngle(a), kPi);
  }
}

/// T frames x 32 joints of random local rotations.
std::vector<Eigen::Matrix3d> RandomFrames(int num_frames, std::mt19937* rng) {
  std::vector<Eigen::Matrix3d> R(num_frames * kNumJoints);
  for (Eigen::Matrix3d& r : R) r = RandomRotation(rng);
  return R;
}

TEST(EulerAngleErrorTest, IdenticalPredictionAndTruthGiveZero) {
  std::mt19937 rng(2);
  const std::vector<Eigen::Matrix3d> R = RandomFrames(25, &rng);
  const Eigen::VectorXd err = CalcEulerAngleErrors(R, R, 25);
  ASSERT_EQ(err.size(), 25);
  EXPECT_EQ(err.cwiseAbs().maxCoeff(), 0.0);
}

TEST(EulerAngleErrorTest, MatchesTheSpecFormulasOnRandomRotations) {
  std::mt19937 rng(3);
  const int num_frames = 4;
  const std::vector<Eigen::Matrix3d> truth = RandomFrames(num_frames, &rng);
  const std::vector<Eigen::Matrix3d> predicted = RandomFrames(num_frames, &rng);
  const MeanAngleErrorOptions options;
  const Eigen::VectorXd err = CalcEulerAngleErrors(truth, predicted, num_frames, options);
  for (const bool wrap : {true, false}) {
    MeanAngleErrorOptions o = options;
    o.wrap = wrap;
    const Eigen::VectorXd e = CalcEulerAngleErrors(truth, predicted, num_frames, o);
    for (int t = 0; t < num_frames; ++t) {
      double sum = 0.0;
      for (int j = 1; j < kNumJoints; ++j) {
        if (std::find(o.zeroed_joints.begin(), o.zeroed_joints.end(), j) != o.zeroed_joints.end()) {
          continue;
        }
        const Eigen::Vector3d d =
            SpecEulerZyx(truth[t * kNumJoints + j]) - SpecEulerZyx(predicted[t * kNumJoints + j]);
        for (int k = 0; k < 3; ++k) {
          const double dk = wrap ? PythonWrap(d[k]) : d[k];
          sum += dk * dk;
        }
      }
      EXPECT_NEAR(e[t], std::sqrt(sum), 1e-10) << "t = " << t << " wrap = " << wrap;
    }
  }
  EXPECT_GT(err.minCoeff(), 1.0);  // random rotations differ a lot
}

TEST(EulerAngleErrorTest, WrapsAcrossPlusMinusPi) {
  // Joint 1 turned about z by pi - 0.01 in the truth and by -(pi - 0.01) in the prediction:
  // 0.02 rad apart, but alpha differs by 2 pi - 0.02.
  std::vector<Eigen::Matrix3d> truth(kNumJoints, Eigen::Matrix3d::Identity());
  std::vector<Eigen::Matrix3d> predicted = truth;
  truth[1] = Rot(kPi - 0.01, Eigen::Vector3d::UnitZ());
  predicted[1] = Rot(-(kPi - 0.01), Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(CalcEulerAngleErrors(truth, predicted, 1)[0], 0.02, 1e-12);
  MeanAngleErrorOptions no_wrap;
  no_wrap.wrap = false;
  EXPECT_NEAR(CalcEulerAngleErrors(truth, predicted, 1, no_wrap)[0], 2.0 * kPi - 0.02, 1e-12);
}

TEST(EulerAngleErrorTest, KnownErrorsAndZeroedJoints) {
  std::vector<Eigen::Matrix3d> truth(2 * kNumJoints, Eigen::Matrix3d::Identity());
  std::vector<Eigen::Matrix3d> predicted = truth;
  // Frame 0: joint 2 off by 0.3 about x, joint 17 by 0.4 about y -> 0.5. Frame 1: the root and
  // static joint 15 off, which the protocol ignores.
  predicted[2] = Rot(0.3, Eigen::Vector3d::UnitX());
  predicted[17] = Rot(0.4, Eigen::Vector3d::UnitY());
  predicted[kNumJoints + 0] = Rot(0.7, Eigen::Vector3d::UnitZ());
  predicted[kNumJoints + 15] = Rot(0.2, Eigen::Vector3d::UnitX());
  const Eigen::VectorXd err = CalcEulerAngleErrors(truth, predicted, 2);
  EXPECT_NEAR(err[0], 0.5, 1e-14);
  EXPECT_EQ(err[1], 0.0);
  MeanAngleErrorOptions all;
  all.zeroed_joints.clear();
  EXPECT_NEAR(CalcEulerAngleErrors(truth, predicted, 2, all)[1], std::hypot(0.7, 0.2), 1e-14);
}

TEST(EulerAngleErrorTest, TruthStdFilterDropsDimensionsTheTruthHoldsStill) {
  // Joint 2's truth turns about x over the two frames (x Euler angle varies); joint 17's truth
  // stays at the identity. Both predictions are off, so only the filter tells them apart.
  std::vector<Eigen::Matrix3d> truth(2 * kNumJoints, Eigen::Matrix3d::Identity());
  truth[kNumJoints + 2] = Rot(0.1, Eigen::Vector3d::UnitX());
  std::vector<Eigen::Matrix3d> predicted = truth;
  for (int t = 0; t < 2; ++t) {
    predicted[t * kNumJoints + 2] = truth[t * kNumJoints + 2] * Rot(0.3, Eigen::Vector3d::UnitX());
    predicted[t * kNumJoints + 17] = Rot(0.4, Eigen::Vector3d::UnitY());
  }
  MeanAngleErrorOptions ma;
  ma.min_truth_std = 1e-4;  // the x dimension of joint 2 has std 0.05
  const Eigen::VectorXd all = CalcEulerAngleErrors(truth, predicted, 2);
  const Eigen::VectorXd kept = CalcEulerAngleErrors(truth, predicted, 2, ma);
  for (int t = 0; t < 2; ++t) {
    EXPECT_NEAR(all[t], 0.5, 1e-14) << "frame " << t;
    EXPECT_NEAR(kept[t], 0.3, 1e-14) << "frame " << t;
  }
  ma.min_truth_std = 0.06;  // above joint 2's std too: nothing left
  EXPECT_EQ(CalcEulerAngleErrors(truth, predicted, 2, ma).maxCoeff(), 0.0);
  ma.min_truth_std = -1.0;
  EXPECT_THROW(CalcEulerAngleErrors(truth, predicted, 2, ma), std::invalid_argument);
}

TEST(EulerAngleErrorTest, DefaultZeroedJointsAreRootAndStaticJoints) {
  const std::span<const int> static_joints = StaticJoints();
  const std::vector<int> expected(static_joints.begin(), static_joints.end());
  EXPECT_EQ(MeanAngleErrorOptions().zeroed_joints, expected);
}

TEST(EulerAngleErrorTest, RejectsBadInput) {
  const std::vector<Eigen::Matrix3d> a(2 * kNumJoints, Eigen::Matrix3d::Identity());
  const std::vector<Eigen::Matrix3d> b(kNumJoints, Eigen::Matrix3d::Identity());
  EXPECT_THROW(CalcEulerAngleErrors(a, b, 1), std::invalid_argument);
  EXPECT_THROW(CalcEulerAngleErrors(a, a, 3), std::invalid_argument);
  MeanAngleErrorOptions bad;
  bad.zeroed_joints = {40};
  EXPECT_THROW(CalcEulerAngleErrors(a, a, 2, bad), std::invalid_argument);
}

TEST(ChordalMeanTest, SymmetricPerturbationsAverageToTheCentre) {
  std::mt19937 rng(4);
  const Eigen::Matrix3d R0 = RandomRotation(&rng);
  std::vector<Eigen::Matrix3d> R;
  for (const Eigen::Vector3d& axis :
       {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0.3, 1, -0.2), Eigen::Vector3d(-1, 2, 3)}) {
    for (const double angle : {0.2, 0.9}) {
      R.push_back(R0 * Rot(angle, axis));
      R.push_back(R0 * Rot(-angle, axis));
    }
  }
  const Eigen::Matrix3d mean = CalcChordalMeanRotation(R);
  EXPECT_TRUE(CompareMatrices(mean, R0, 1e-12));
  // The element-wise mean alone is not a rotation here.
  Eigen::Matrix3d plain = Eigen::Matrix3d::Zero();
  for (const auto& r : R) plain += r / R.size();
  EXPECT_GT((plain - R0).norm(), 0.05);
  // One rotation is its own mean; rotations about one axis average to the mean angle.
  EXPECT_TRUE(CompareMatrices(CalcChordalMeanRotation(std::vector{R0}), R0, 1e-14));
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  EXPECT_TRUE(
      CompareMatrices(CalcChordalMeanRotation(std::vector{Rot(0.1, z), Rot(0.3, z), Rot(0.5, z)}),
                      Rot(0.3, z), 1e-14));
}

TEST(ChordalMeanTest, ReflectionIsFixedByTheDeterminant) {
  // 3 Rx(pi) + 2 Ry(pi) + 2 Rz(pi) sums to diag(-1, -3, -3): det < 0, so U Vᵀ = -I is a
  // reflection; the nearest rotation flips the weakest direction: diag(1, -1, -1) = Rx(pi).
  std::vector<Eigen::Matrix3d> R;
  for (int i = 0; i < 3; ++i) R.push_back(Rot(kPi, Eigen::Vector3d::UnitX()));
  for (int i = 0; i < 2; ++i) R.push_back(Rot(kPi, Eigen::Vector3d::UnitY()));
  for (int i = 0; i < 2; ++i) R.push_back(Rot(kPi, Eigen::Vector3d::UnitZ()));
  const Eigen::Matrix3d mean = CalcChordalMeanRotation(R);
  EXPECT_NEAR(mean.determinant(), 1.0, 1e-12);
  EXPECT_TRUE(
      CompareMatrices(mean, Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix(), 1e-12));
  EXPECT_THROW(CalcChordalMeanRotation(std::vector<Eigen::Matrix3d>{}), std::invalid_argument);
}

TEST(ChordalMeanTest, ManyItemsUseSampleMajorLayout) {
  // 2 samples x 3 items: item p averages R[p] and R[3 + p].
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  const std::vector<Eigen::Matrix3d> R = {Rot(0.0, x), Rot(0.2, x), Rot(0.4, x),
                                          Rot(0.2, x), Rot(0.4, x), Rot(0.6, x)};
  const std::vector<Eigen::Matrix3d> means = CalcChordalMeanRotations(R, 2);
  ASSERT_EQ(means.size(), 3u);
  for (int p = 0; p < 3; ++p) EXPECT_TRUE(CompareMatrices(means[p], Rot(0.1 + 0.2 * p, x), 1e-14));
  EXPECT_THROW(CalcChordalMeanRotations(R, 4), std::invalid_argument);
}

TEST(MeanAngleErrorAccumulatorTest, PerActionMeansAndTableMean) {
  auto curve = [](double a) { return Eigen::VectorXd::Constant(25, a); };
  MeanAngleErrorAccumulator acc;
  acc.Add(0, "walking", curve(1.0));
  acc.Add(1, "walking", curve(3.0));
  acc.Add(2, "eating", curve(0.5));
  const MeanAngleErrorSummary s = acc.Finalize();
  ASSERT_EQ(s.actions, (std::vector<std::string>{"eating", "walking"}));
  EXPECT_EQ(s.num_windows, (std::vector<int>{1, 2}));
  EXPECT_DOUBLE_EQ(s.action_mean[1][0], 2.0);
  // The table is the mean of the action curves (1.25), not of the windows (1.5).
  EXPECT_DOUBLE_EQ(s.table_mean[24], 1.25);
  Eigen::VectorXd ramp(25);
  for (int t = 0; t < 25; ++t) ramp[t] = t + 1;
  EXPECT_TRUE(CompareMatrices(
      MeanAngleErrorSummary::AtReportFrames(ramp),
      Eigen::Map<const Eigen::Array<int, 8, 1>>(kMaeReportFrames.data()).cast<double>().matrix(),
      0.0));
  EXPECT_THROW(MeanAngleErrorSummary::AtReportFrames(Eigen::VectorXd::Zero(10)),
               std::invalid_argument);
  EXPECT_THROW(acc.Add(3, "eating", Eigen::VectorXd::Zero(10)), std::invalid_argument);
  acc.Add(2, "eating", curve(0.5));
  EXPECT_THROW(acc.Finalize(), std::invalid_argument);  // window 2 twice
}

TEST(MeanAngleErrorAccumulatorTest, MergeOrderDoesNotChangeTheBits) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 2.0);
  std::vector<Eigen::VectorXd> curves(40, Eigen::VectorXd(25));
  for (auto& c : curves) {
    for (int t = 0; t < 25; ++t) c[t] = u(rng);
  }
  const std::vector<std::string> actions = {"a", "b", "c"};
  MeanAngleErrorAccumulator serial, even, odd;
  for (int w = 0; w < 40; ++w) serial.Add(w, actions[w % 3], curves[w]);
  for (int w = 39; w >= 0; --w) (w % 2 == 0 ? even : odd).Add(w, actions[w % 3], curves[w]);
  MeanAngleErrorAccumulator merged;
  merged.Merge(odd);
  merged.Merge(even);
  const MeanAngleErrorSummary a = serial.Finalize(), b = merged.Finalize();
  EXPECT_EQ(a.table_mean, b.table_mean);
  for (std::size_t i = 0; i < a.action_mean.size(); ++i)
    EXPECT_EQ(a.action_mean[i], b.action_mean[i]);
}

}  // namespace
}  // namespace foresight
