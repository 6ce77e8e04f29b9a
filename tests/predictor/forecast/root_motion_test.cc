// Tests predictor/src/forecast/root_motion.cc: the constant-velocity root model against closed
// forms (a straight walk, a turn at a known yaw rate), the covariance term, and the contract.
#include "foresight/predictor/root_motion.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace foresight {
namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kDt = 0.04;
constexpr int kSteps = 50;
constexpr int kJoints = 4;

Matrix3d RotZ(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitZ()).toRotationMatrix(); }

Isometry3d Pose(const Vector3d& p, const Matrix3d& R) {
  Isometry3d X = Isometry3d::Identity();
  X.linear() = R;
  X.translation() = p;
  return X;
}

// An occupancy in H: a fixed body (joint j at a known offset) with a random PSD covariance per
// joint and step (zero at step 0).
Occupancy MakeOccupancy(std::uint64_t seed = 3) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Occupancy occ;
  occ.dt = kDt;
  for (int k = 0; k <= kSteps; ++k) {
    Eigen::Matrix3Xd mean(3, kJoints);
    mean.col(0) = Vector3d(0, 0, 0);
    mean.col(1) = Vector3d(0.1, 0.5, 0.0);
    mean.col(2) = Vector3d(-0.2, 0.3, 0.25 + 0.001 * k);
    mean.col(3) = Vector3d(0.05, -0.8, 0.1);
    occ.mean_p_HJ.push_back(mean);
    std::vector<Matrix3d> cov(kJoints, Matrix3d::Zero());
    Eigen::Matrix3Xd sigma = Eigen::Matrix3Xd::Zero(3, kJoints);
    if (k > 0) {
      for (int j = 0; j < kJoints; ++j) {
        Matrix3d A;
        for (int i = 0; i < 9; ++i) A(i) = 0.01 * k * normal(rng) / kSteps;
        cov[j] = A * A.transpose();
        sigma.col(j) = cov[j].diagonal().cwiseSqrt();
      }
    }
    occ.cov_p_HJ.push_back(cov);
    occ.sigma_p_HJ.push_back(sigma);
  }
  return occ;
}

TEST(RootMotionTest, StraightWalkAtKnownSpeedExtrapolatesExactly) {
  // Walking along (cos 0.3, sin 0.3) at 1.4 m/s with a constant heading; a vertical bob of the
  // root must not leak into the (horizontal) velocity.
  const Matrix3d R = RotZ(0.3);
  const Vector3d dir(std::cos(0.3), std::sin(0.3), 0.0);
  std::vector<Isometry3d> past;
  for (int i = 0; i < 8; ++i) {
    const double t = i * kDt;
    past.push_back(Pose(Vector3d(1.0, -2.0, 0.9 + 0.02 * std::sin(20 * t)) + 1.4 * t * dir, R));
  }
  const RootVelocity v = EstimateRootVelocity(past, {});
  EXPECT_EQ(v.num_intervals, 5);
  EXPECT_NEAR((v.v_O - 1.4 * dir).norm(), 0.0, 1e-12);
  EXPECT_NEAR(v.yaw_rate, 0.0, 1e-12);

  const Occupancy occ_H = MakeOccupancy();
  const Occupancy occ_O = ApplyRootMotion(occ_H, past, {});
  ASSERT_EQ(occ_O.num_steps(), kSteps);
  EXPECT_EQ(occ_O.dt, kDt);
  for (int k : {0, 1, 10, 25, 50}) {
    const Vector3d p_k = past.back().translation() + 1.4 * k * kDt * dir;
    for (int j = 0; j < kJoints; ++j) {
      const Vector3d expected = p_k + R * occ_H.mean_p_HJ[k].col(j);
      EXPECT_NEAR((occ_O.mean_p_HJ[k].col(j) - expected).norm(), 0.0, 1e-12) << k << " " << j;
    }
  }
}

TEST(RootMotionTest, TurnAtKnownYawRateRotatesTheBodyAboutTheRoot) {
  // Turning on the spot at -0.8 rad/s (heading-only poses as the simulation's replay gives).
  const double omega = -0.8;
  const Vector3d p(0.5, 0.5, 1.0);
  std::vector<Isometry3d> past;
  for (int i = 0; i < 6; ++i) past.push_back(Pose(p, RotZ(2.0 + omega * i * kDt)));
  const RootVelocity v = EstimateRootVelocity(past, {});
  EXPECT_NEAR(v.yaw_rate, omega, 1e-12);
  EXPECT_NEAR(v.v_O.norm(), 0.0, 1e-12);
  const Occupancy occ_H = MakeOccupancy();
  const Occupancy occ_O = ApplyRootMotion(occ_H, past, {});
  for (int k : {1, 25, 50}) {
    const Matrix3d R_k = RotZ(2.0 + omega * 5 * kDt + omega * k * kDt);
    for (int j = 0; j < kJoints; ++j) {
      const Vector3d expected = p + R_k * occ_H.mean_p_HJ[k].col(j);
      EXPECT_NEAR((occ_O.mean_p_HJ[k].col(j) - expected).norm(), 0.0, 1e-12);
      // Rotation about the root keeps every joint's distance to it.
      EXPECT_NEAR((occ_O.mean_p_HJ[k].col(j) - p).norm(), occ_H.mean_p_HJ[k].col(j).norm(), 1e-12);
    }
  }
  // The covariance turns with the body: the rotated H covariance plus the horizontal term.
  const int k = 30, j = 2;
  const Matrix3d R_k = RotZ(2.0 + omega * (5 + k) * kDt);
  const double s = 0.5 * 0.5 * std::pow(k * kDt, 2);
  const Matrix3d expected = R_k * occ_H.cov_p_HJ[k][j] * R_k.transpose() +
                            s * s * Eigen::Vector3d(1, 1, 0).asDiagonal().toDenseMatrix();
  EXPECT_NEAR((occ_O.cov_p_HJ[k][j] - expected).norm(), 0.0, 1e-14);
}

TEST(RootMotionTest, FastTurnIsSummedOverIntervals) {
  // 2.5 rad per interval over 5 intervals: 12.5 rad in total, more than 2 pi.
  std::vector<Isometry3d> past;
  for (int i = 0; i < 6; ++i) past.push_back(Pose(Vector3d::Zero(), RotZ(2.5 * i)));
  EXPECT_NEAR(EstimateRootVelocity(past, {}).yaw_rate, 2.5 / kDt, 1e-9);
}

TEST(RootMotionTest, UsesOnlyTheLastWindowAndFewerPosesWhenShort) {
  // At rest for 10 poses, then 3 intervals at 2 m/s along +x: a window of 3 sees only the walk.
  std::vector<Isometry3d> past;
  for (int i = 0; i < 10; ++i) past.push_back(Pose(Vector3d::Zero(), Matrix3d::Identity()));
  for (int i = 1; i <= 3; ++i) {
    past.push_back(Pose(Vector3d(2.0 * i * kDt, 0, 0), Matrix3d::Identity()));
  }
  RootMotionOptions options;
  options.velocity_window = 3;
  EXPECT_NEAR(EstimateRootVelocity(past, options).v_O.x(), 2.0, 1e-12);
  // Window 5 averages 2 intervals at rest and 3 at 2 m/s.
  EXPECT_NEAR(EstimateRootVelocity(past, {}).v_O.x(), 2.0 * 3 / 5, 1e-12);
  // Three poses with window 5: two intervals.
  const std::vector<Isometry3d> three(past.end() - 3, past.end());
  const RootVelocity v = EstimateRootVelocity(three, {});
  EXPECT_EQ(v.num_intervals, 2);
  EXPECT_NEAR(v.v_O.x(), 2.0, 1e-12);
}

TEST(RootMotionTest, SinglePoseGivesZeroVelocityAndOnlyAFrameChange) {
  const Isometry3d X = Pose(Vector3d(3, 1, 0.8), RotZ(1.0));
  const std::vector<Isometry3d> past = {X};
  const RootVelocity v = EstimateRootVelocity(past, {});
  EXPECT_EQ(v.num_intervals, 0);
  EXPECT_EQ(v.v_O, Vector3d::Zero());
  EXPECT_EQ(v.yaw_rate, 0.0);
  RootMotionOptions frozen;
  frozen.acceleration_sd = 0.0;
  const Occupancy occ_H = MakeOccupancy();
  const Occupancy occ_O = ApplyRootMotion(occ_H, past, frozen);
  for (int k = 0; k <= kSteps; k += 7) {
    for (int j = 0; j < kJoints; ++j) {
      EXPECT_NEAR((occ_O.mean_p_HJ[k].col(j) - X * Vector3d(occ_H.mean_p_HJ[k].col(j))).norm(), 0.0,
                  1e-12);
      const Matrix3d cov = X.linear() * occ_H.cov_p_HJ[k][j] * X.linear().transpose();
      EXPECT_NEAR((occ_O.cov_p_HJ[k][j] - cov).norm(), 0.0, 1e-15);
    }
  }
  // Step 0 keeps zero covariance even with the acceleration term (tau = 0).
  const Occupancy with_sd = ApplyRootMotion(occ_H, past, {});
  EXPECT_EQ(with_sd.sigma_p_HJ[0].norm(), 0.0);
  EXPECT_GT(with_sd.sigma_p_HJ[1].norm(), 0.0);
}

TEST(RootMotionTest, CovarianceStaysSymmetricPsdAndGrowsWithTau) {
  std::vector<Isometry3d> past;
  for (int i = 0; i < 6; ++i) {
    past.push_back(Pose(Vector3d(0.03 * i, 0.01 * i, 0.9), RotZ(0.1 * i)));
  }
  // A zero H covariance isolates the root term: s(tau)^2 on each horizontal axis, 0 vertically.
  Occupancy still = MakeOccupancy();
  for (auto& step : still.cov_p_HJ) {
    for (auto& c : step) c.setZero();
  }
  for (auto& sigma : still.sigma_p_HJ) sigma.setZero();
  RootMotionOptions options;
  options.acceleration_sd = 0.7;
  const Occupancy root_only = ApplyRootMotion(still, past, options);
  double previous = -1.0;
  for (int k = 0; k <= kSteps; ++k) {
    const double tau = k * kDt;
    const double s = 0.5 * 0.7 * tau * tau;
    const Eigen::Vector3d sigma = root_only.sigma_p_HJ[k].col(1);
    EXPECT_NEAR(sigma.x(), s, 1e-12);
    EXPECT_NEAR(sigma.y(), s, 1e-12);
    EXPECT_NEAR(sigma.z(), 0.0, 1e-12);
    EXPECT_GE(sigma.x(), previous);
    previous = sigma.x();
  }
  const Occupancy occ_H = MakeOccupancy(11);
  const Occupancy occ_O = ApplyRootMotion(occ_H, past, options);
  for (int k = 0; k <= kSteps; ++k) {
    for (int j = 0; j < kJoints; ++j) {
      const Matrix3d& c = occ_O.cov_p_HJ[k][j];
      EXPECT_EQ((c - c.transpose()).norm(), 0.0);
      const Eigen::Vector3d eig = Eigen::SelfAdjointEigenSolver<Matrix3d>(c).eigenvalues();
      EXPECT_GE(eig.minCoeff(), -1e-15);
      // The trace is rotation invariant: H's trace plus 2 s^2.
      const double s = 0.5 * 0.7 * std::pow(k * kDt, 2);
      EXPECT_NEAR(c.trace(), occ_H.cov_p_HJ[k][j].trace() + 2 * s * s, 1e-14);
      EXPECT_NEAR((occ_O.sigma_p_HJ[k].col(j) - c.diagonal().cwiseSqrt()).norm(), 0.0, 1e-15);
    }
  }
}

TEST(RootMotionTest, ArchiveUpAxisRemovesTheVerticalComponent) {
  // In the archive's axes (+y up) a root moving diagonally up and along +z walks along +z only.
  std::vector<Isometry3d> past;
  for (int i = 0; i < 6; ++i) {
    past.push_back(Pose(Vector3d(0, 0.5 * i * kDt, 1.2 * i * kDt), Matrix3d::Identity()));
  }
  RootMotionOptions options;
  options.up = Vector3d::UnitY();
  const RootVelocity v = EstimateRootVelocity(past, options);
  EXPECT_NEAR((v.v_O - Vector3d(0, 0, 1.2)).norm(), 0.0, 1e-12);
}

TEST(RootMotionTest, InvalidInputThrows) {
  const std::vector<Isometry3d> past = {Isometry3d::Identity()};
  const Occupancy occ = MakeOccupancy();
  std::string error;
  RootMotionOptions o;
  o.velocity_window = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, ::testing::HasSubstr("velocity_window = 0"));
  EXPECT_THROW(ApplyRootMotion(occ, past, o), std::invalid_argument);
  o = {};
  o.acceleration_sd = -1;
  EXPECT_THROW(ApplyRootMotion(occ, past, o), std::invalid_argument);
  o = {};
  o.up = Vector3d(0, 0, 2);
  EXPECT_THROW(ApplyRootMotion(occ, past, o), std::invalid_argument);
  o = {};
  o.pose_dt = 0;
  EXPECT_THROW(EstimateRootVelocity(past, o), std::invalid_argument);
  EXPECT_THROW(ApplyRootMotion(occ, std::span<const Isometry3d>(), {}), std::invalid_argument);
  Occupancy broken = occ;
  broken.cov_p_HJ.pop_back();
  EXPECT_THROW(ApplyRootMotion(broken, past, {}), std::invalid_argument);
  broken = occ;
  broken.sigma_p_HJ[3].resize(3, 2);
  EXPECT_THROW(ApplyRootMotion(broken, past, {}), std::invalid_argument);
}

}  // namespace
}  // namespace foresight
