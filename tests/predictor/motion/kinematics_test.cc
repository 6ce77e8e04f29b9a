// Tests predictor/src/motion/kinematics.cc: forward kinematics of evaluation.md section 4 on
// closed forms and on a whole real sequence (bone lengths, an upright skeleton).
#include "foresight/predictor/kinematics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <numbers>

#include "common/test_util.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/predictor/rotation.h"

namespace foresight {
namespace {

using testing::CompareMatrices;

constexpr double kFkTolerance = 1e-12;  // m
// FK of archive frames uses MA's exp-map (rotation.h), orthonormal to ~1e-7: bone lengths agree
// with the offsets to 4e-5 mm (evaluation.md 4; 8e-5 mm with the root rotation applied).
constexpr double kArchiveBoneTolerance = 1e-7;  // m

TEST(KinematicsTest, IdentityPoseIsSumOfOffsets) {
  const Skeleton& s = H36mSkeleton();
  std::vector<Eigen::Matrix3d> R(32, Eigen::Matrix3d::Identity());
  KinematicsData data(s);
  CalcForwardKinematics(s, R, {}, &data);
  for (int j = 0; j < 32; ++j) {
    Eigen::Vector3d expected = Eigen::Vector3d::Zero();
    for (int k = j; k > 0; k = s.parent[k]) expected += s.p_PJ.col(k);
    EXPECT_TRUE(CompareMatrices(data.p_HJ.col(j), expected, kFkTolerance)) << j;
  }
  // Head top (15) at 0.1 + 233.4 + 257.1 + 121.1 + 115.0 mm above the hips.
  EXPECT_NEAR(data.p_HJ(1, 15), (0.1 + 233.383263 + 257.077681 + 121.134938 + 115.002227) / 1000,
              kFkTolerance);
}

TEST(KinematicsTest, OneJointRotatedByHand) {
  // Right knee (2) with exp-map (pi/2, 0, 0): R_PJ = Rx(-90 deg) (archive convention), so the
  // shin (0, -0.4542, 0) in the knee's frame ends up along +z: Rx(-90 deg) (0, -1, 0) = (0, 0, 1).
  const Skeleton& s = H36mSkeleton();
  std::vector<Eigen::Matrix3d> R(32, Eigen::Matrix3d::Identity());
  R[2] = ExactExpmapToRotation(Eigen::Vector3d(std::numbers::pi / 2, 0, 0));
  KinematicsData data(s);
  CalcForwardKinematics(s, R, {}, &data);
  const Eigen::Vector3d knee(-0.132948591, -0.442894612, 0.0);
  EXPECT_TRUE(CompareMatrices(data.p_HJ.col(2), knee, kFkTolerance));
  EXPECT_TRUE(
      CompareMatrices(data.p_HJ.col(3), knee + Eigen::Vector3d(0, 0, 0.454206447), kFkTolerance));
  // The toe offset (0, 0, 0.1628) in the foot frame, which has the knee's rotation: to +y.
  EXPECT_TRUE(CompareMatrices(data.p_HJ.col(4), knee + Eigen::Vector3d(0, 0.162767078, 0.454206447),
                              kFkTolerance));
  EXPECT_TRUE(CompareMatrices(data.R_HJ[4], R[2], kFkTolerance));
  // The other leg did not move.
  EXPECT_TRUE(CompareMatrices(data.p_HJ.col(8), Eigen::Vector3d(0.132948826, -0.897101003, 0),
                              kFkTolerance));
}

TEST(KinematicsTest, RootRotationOnlyWhenAsked) {
  const Skeleton& s = H36mSkeleton();
  std::vector<Eigen::Matrix3d> R(32, Eigen::Matrix3d::Identity());
  R[0] = ExactExpmapToRotation(Eigen::Vector3d(0, std::numbers::pi / 2, 0));  // Ry(-90 deg)
  KinematicsData data(s);
  CalcForwardKinematics(s, R, {}, &data);
  EXPECT_TRUE(CompareMatrices(data.p_HJ.col(1), s.p_PJ.col(1), kFkTolerance));
  CalcForwardKinematics(s, R, {.apply_root_rotation = true}, &data);
  // Ry(-90) (x, 0, 0) = (0, 0, x).
  EXPECT_TRUE(CompareMatrices(data.p_HJ.col(1), Eigen::Vector3d(0, 0, -0.132948591), kFkTolerance));
}

TEST(KinematicsTest, ChecksSizes) {
  const Skeleton& s = H36mSkeleton();
  std::vector<Eigen::Matrix3d> R(31, Eigen::Matrix3d::Identity());
  KinematicsData data(s);
  EXPECT_THROW(CalcForwardKinematics(s, R, {}, &data), std::invalid_argument);
  EXPECT_THROW(CalcJointPositionsFromArchiveFrame(s, Eigen::VectorXd::Zero(98)),
               std::invalid_argument);
}

class RealSequenceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    values_ = new Eigen::MatrixXd(
        ReadArchiveFile(testing::DataRoot() / "dataset" / "S1" / "walking_1.txt.gz"));
  }
  static void TearDownTestSuite() { delete values_; }
  static Eigen::MatrixXd* values_;
};
Eigen::MatrixXd* RealSequenceTest::values_ = nullptr;

TEST_F(RealSequenceTest, BoneLengthsEqualOffsetsOverWholeSequence) {
  const Skeleton& s = H36mSkeleton();
  double worst = 0.0;        // archive path (MA's exp-map)
  double worst_exact = 0.0;  // exact rotations
  KinematicsData data(s);
  std::vector<Eigen::Matrix3d> R(32);
  for (Eigen::Index t = 0; t < values_->cols(); ++t) {
    for (bool root : {false, true}) {
      const KinematicsOptions options{.apply_root_rotation = root};
      const Eigen::Matrix3Xd p_HJ = CalcJointPositionsFromArchiveFrame(s, values_->col(t), options);
      for (int j = 0; j < 32; ++j)
        R[j] = ExactExpmapToRotation(values_->col(t).segment<3>(3 + 3 * j));
      CalcForwardKinematics(s, R, options, &data);
      for (int j = 1; j < 32; ++j) {
        const double offset = s.p_PJ.col(j).norm();
        worst = std::max(worst, std::abs((p_HJ.col(j) - p_HJ.col(s.parent[j])).norm() - offset));
        worst_exact = std::max(
            worst_exact, std::abs((data.p_HJ.col(j) - data.p_HJ.col(s.parent[j])).norm() - offset));
      }
    }
  }
  EXPECT_EQ(values_->cols(), 3476);
  EXPECT_LT(worst, kArchiveBoneTolerance);
  EXPECT_LT(worst_exact, kFkTolerance);
}

TEST_F(RealSequenceTest, UprightOnS1Walking1) {
  const Skeleton& s = H36mSkeleton();
  // Frame 100 (50 Hz): head top y = +0.656 m, feet y about -0.84 m (evaluation.md 4).
  const Eigen::Matrix3Xd p100 = CalcJointPositionsFromArchiveFrame(s, values_->col(100));
  EXPECT_NEAR(p100(1, 15), 0.656, 0.001);
  EXPECT_NEAR(p100(1, 3), -0.84, 0.02);
  EXPECT_NEAR(p100(1, 8), -0.84, 0.02);
  // Every frame: head above the neck above the hips, knees and feet below the hips.
  for (Eigen::Index t = 0; t < values_->cols(); ++t) {
    const Eigen::Matrix3Xd p = CalcJointPositionsFromArchiveFrame(s, values_->col(t));
    ASSERT_GT(p(1, 15), p(1, 13)) << t;
    ASSERT_GT(p(1, 13), 0.4) << t;
    for (int j : {2, 7}) ASSERT_LT(p(1, j), -0.3) << t;
    for (int j : {3, 8}) ASSERT_LT(p(1, j), -0.6) << t;  // a lifted foot in a stride
    // The hips are fixed points when the root is the identity (evaluation.md 7.1).
    ASSERT_TRUE(CompareMatrices(p.col(1), s.p_PJ.col(1), kFkTolerance));
  }
}

}  // namespace
}  // namespace foresight
