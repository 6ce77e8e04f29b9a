// Tests src/sim/baseline_forecasters.cc: the constant-velocity forecaster against a hand
// calculation (means, sigmas, covariances and the part regions CalcPredictedRegions makes of
// them), and the oracle against the replay's keyframes on real data (S9 directions), clamped
// at the recording's end.
#include "foresight/sim/baseline_forecasters.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "common/test_util.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/predictor/skeleton.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/replay.h"
#include "foresight/sim/separation.h"

namespace foresight::sim {
namespace {

// Every joint j at (0.01 j, 0.1, 1.0) in the older pose and moved by (0.04, -0.02, 0.01) m in
// the newest one, 0.04 s later: v = (1, -0.5, 0.25) m/s for every joint.
struct TwoPoses {
  Eigen::Matrix3Xd previous = Eigen::Matrix3Xd::Zero(3, kNumJoints);
  Eigen::Matrix3Xd last = Eigen::Matrix3Xd::Zero(3, kNumJoints);
  TwoPoses() {
    for (int j = 0; j < kNumJoints; ++j) {
      previous.col(j) = Eigen::Vector3d(0.01 * j, 0.1, 1.0);
      last.col(j) = previous.col(j) + Eigen::Vector3d(0.04, -0.02, 0.01);
    }
  }
};

TEST(ConstantVelocityOccupancyTest, MatchesTheHandCalculation) {
  const TwoPoses poses;
  ConstantVelocityOptions options;  // F = 50, dt = 0.04 s, 0.5 m/s^2
  const Occupancy occ = CalcConstantVelocityOccupancy(poses.previous, poses.last, options);
  ASSERT_EQ(occ.num_steps(), 50);
  EXPECT_DOUBLE_EQ(occ.dt, 0.04);
  ASSERT_EQ(occ.sigma_p_HJ.size(), 51u);
  ASSERT_EQ(occ.cov_p_HJ.size(), 51u);
  const Eigen::Vector3d v(1.0, -0.5, 0.25);
  // Step 0 is the newest observation, without uncertainty.
  EXPECT_TRUE(occ.mean_p_HJ[0].isApprox(poses.last, 1e-15));
  EXPECT_EQ(occ.sigma_p_HJ[0].norm(), 0.0);
  // Step 25 (1 s): p_last + v * 1 s; sigma = 0.5 * 0.5 * 1^2 = 0.25 m on every axis.
  for (int j : {0, 14, 31}) {
    SCOPED_TRACE(j);
    const Eigen::Vector3d expected = poses.last.col(j) + v;
    EXPECT_NEAR((occ.mean_p_HJ[25].col(j) - expected).norm(), 0.0, 1e-12);
    EXPECT_NEAR(occ.sigma_p_HJ[25](0, j), 0.25, 1e-12);
    EXPECT_NEAR(occ.sigma_p_HJ[25](2, j), 0.25, 1e-12);
    EXPECT_TRUE(occ.cov_p_HJ[25][j].isApprox(0.0625 * Eigen::Matrix3d::Identity(), 1e-12));
    // Step 50 (2 s): p_last + 2 v; sigma = 0.25 * 4 = 1 m.
    EXPECT_NEAR((occ.mean_p_HJ[50].col(j) - (poses.last.col(j) + 2.0 * v)).norm(), 0.0, 1e-12);
    EXPECT_NEAR(occ.sigma_p_HJ[50](1, j), 1.0, 1e-12);
  }
  // Step 10 (0.4 s): sigma = 0.25 * 0.16 = 0.04 m.
  EXPECT_NEAR(occ.sigma_p_HJ[10](0, 5), 0.04, 1e-12);

  // The head region at 1 s (a sphere on joint 14): kappa sigma + r_head + Z_d + half a step of
  // motion = 2.8 * 0.25 + 0.12 + 0.02 + 0.5 * |v| 0.04.
  const auto regions = CalcPredictedRegions(occ, PredictedRegionOptions{});
  const Capsule& head = regions[24][static_cast<int>(HumanPart::kHead)];
  EXPECT_NEAR(head.radius, 2.8 * 0.25 + 0.12 + 0.02 + 0.5 * v.norm() * 0.04, 1e-12);
  EXPECT_NEAR((head.p0 - (poses.last.col(14) + v)).norm(), 0.0, 1e-12);
}

TEST(ConstantVelocityOccupancyTest, OptionsAndSizesAreChecked) {
  const TwoPoses poses;
  ConstantVelocityOptions options;
  options.num_steps = 3;
  options.acceleration_sd = 0.0;  // no uncertainty at all: sigma stays 0
  const Occupancy occ = CalcConstantVelocityOccupancy(poses.previous, poses.last, options);
  EXPECT_EQ(occ.num_steps(), 3);
  EXPECT_EQ(occ.sigma_p_HJ[3].norm(), 0.0);
  // Equal poses: a person at rest stays where they are.
  const Occupancy rest = CalcConstantVelocityOccupancy(poses.last, poses.last, options);
  EXPECT_TRUE(rest.mean_p_HJ[3].isApprox(poses.last, 1e-15));
  options.num_steps = 0;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, ::testing::HasSubstr("num_steps = 0"));
  EXPECT_THROW(CalcConstantVelocityOccupancy(poses.previous, poses.last, options),
               std::invalid_argument);
  EXPECT_THROW(CalcConstantVelocityOccupancy(Eigen::Matrix3Xd::Zero(3, 17), poses.last, {}),
               std::invalid_argument);
}

class OracleOccupancyTest : public ::testing::Test {
 protected:
  static const Motion& Directions() {
    static const Motion motion =
        ReadMotion(foresight::testing::DataRoot(), SequenceId{"S9", "directions", 1});
    return motion;
  }
};

TEST_F(OracleOccupancyTest, StepJIsTheReplayKeyframeKPlusJ) {
  ReplayOptions options;
  options.position = Eigen::Vector3d(1.0, 0.0, 0.0);
  options.yaw = 3.0;
  const HumanReplay replay(Directions(), 0, 4.0, options);
  const int k = 10;
  const Occupancy occ = CalcOracleOccupancy(replay, k, 50);
  ASSERT_EQ(occ.num_steps(), 50);
  EXPECT_DOUBLE_EQ(occ.dt, HumanReplay::kKeyframeDt);
  HumanPose pose;
  for (int j : {0, 1, 10, 25, 50}) {
    SCOPED_TRACE(j);
    replay.CalcKeyframePose(k + j, &pose);
    EXPECT_EQ(occ.mean_p_HJ[j], pose.p_WJ);  // exactly the recording's future
    EXPECT_EQ(occ.sigma_p_HJ[j].norm(), 0.0);
    EXPECT_EQ(occ.cov_p_HJ[j][14].norm(), 0.0);
  }
  // The person really moves between k and k + 50 (so the test above is not trivially true).
  replay.CalcKeyframePose(k, &pose);
  EXPECT_GT((occ.mean_p_HJ[50] - pose.p_WJ).norm(), 0.01);
  // Zero-width regions: only the body radius, Z_d and the half step of motion remain.
  const auto regions = CalcPredictedRegions(occ, PredictedRegionOptions{});
  const int torso = static_cast<int>(HumanPart::kTorso);
  EXPECT_GE(regions[9][torso].radius, 0.22 + 0.02);
  EXPECT_LT(regions[9][torso].radius, 0.22 + 0.02 + 0.05);
}

TEST_F(OracleOccupancyTest, ClampsAtTheRecordingsEnd) {
  const HumanReplay replay(Directions(), 0, 2.0);
  const int last = replay.num_keyframes() - 1;
  const Occupancy occ = CalcOracleOccupancy(replay, last - 3, 10);
  HumanPose pose;
  replay.CalcKeyframePose(last, &pose);
  EXPECT_EQ(occ.mean_p_HJ[3], pose.p_WJ);
  EXPECT_EQ(occ.mean_p_HJ[10], pose.p_WJ);
  EXPECT_THROW(CalcOracleOccupancy(replay, last + 1, 10), std::invalid_argument);
  EXPECT_THROW(CalcOracleOccupancy(replay, 0, 0), std::invalid_argument);
}

}  // namespace
}  // namespace foresight::sim
