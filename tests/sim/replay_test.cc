// Tests src/sim/replay.cc: the replayed person stands upright in W (z up) with the feet on the
// floor, the mocap bones sit where our FK puts the joints, interpolation hits keyframes exactly
// and lies between them, and root motion moves a walking person.
#include "foresight/sim/replay.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <numbers>

#include "common/test_util.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/sim/humanoid.h"
#include "foresight/sim/mujoco_eigen.h"
#include "foresight/sim/scenario.h"
#include "foresight/sim/scene.h"
#include "mujoco_fixture.h"

namespace foresight::sim {
namespace {

using foresight::testing::CompareMatrices;

constexpr double kPoseTolerance = 1e-9;  // m
constexpr int kHead = 14, kHeadTop = 15, kLeftHand = 19, kRightHand = 27, kLeftFoot = 8,
              kRightFoot = 3, kLeftToe = 9, kRightToe = 4, kLeftUpLeg = 6;

const Motion& S9Walking() {
  static const Motion motion =
      ReadMotion(foresight::testing::DataRoot(), SequenceId{"S9", "walking", 1});
  return motion;
}

class ReplayTest : public testing::MujocoTest {};

TEST_F(ReplayTest, KeyframeMatchesArchiveForwardKinematicsInWorld) {
  ReplayOptions options;
  options.position = Eigen::Vector3d(1.0, 0.5, 0.0);
  options.yaw = std::numbers::pi;  // facing -x
  const int start = 100;
  HumanReplay replay(S9Walking(), start, 1.0, options);
  EXPECT_EQ(replay.num_keyframes(), 26);
  HumanPose pose;
  for (int k : {0, 7, 25}) {
    replay.CalcKeyframePose(k, &pose);
    // Independent path: the archive frame through the predictor's own FK, root frozen, then the
    // documented archive -> world map (y up -> z up, facing +z -> facing +x, then yaw).
    const Eigen::Matrix3Xd p_HJ =
        CalcJointPositionsFromArchiveFrame(H36mSkeleton(), S9Walking().values.col(start + 2 * k));
    Eigen::Matrix3d R_WA;
    R_WA << 0, 0, 1, 1, 0, 0, 0, 1, 0;
    R_WA = Eigen::AngleAxisd(options.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R_WA;
    const Eigen::Vector3d p_WH = options.position + Eigen::Vector3d(0, 0, replay.hip_height());
    const Eigen::Matrix3Xd expected = (R_WA * p_HJ).colwise() + p_WH;
    EXPECT_TRUE(CompareMatrices(pose.p_WJ, expected, kPoseTolerance)) << "keyframe " << k;
  }
}

TEST_F(ReplayTest, PersonIsUprightWithFeetOnTheFloor) {
  HumanReplay replay(S9Walking(), 0, 2.0, ReplayOptions{});
  HumanPose pose;
  for (double t = 0; t <= 2.0; t += 0.1) {
    replay.CalcPose(t, &pose);
    const double foot_z = std::min(pose.p_WJ(2, kLeftFoot), pose.p_WJ(2, kRightFoot));
    EXPECT_GT(pose.p_WJ(2, kHead), foot_z + 1.3) << "t " << t;  // head well above the feet
    EXPECT_GT(pose.p_WJ(2, kHeadTop), pose.p_WJ(2, kHead));
    EXPECT_GT(pose.p_WJ(2, 0), 0.8);  // hips at hip height, not on the floor
    EXPECT_LT(pose.p_WJ(2, 0), 1.1);
    // Feet stay near the floor while walking (toes lowest at about foot_clearance).
    EXPECT_LT(std::min(pose.p_WJ(2, kLeftToe), pose.p_WJ(2, kRightToe)), 0.2);
    EXPECT_GT(std::min(pose.p_WJ(2, kLeftToe), pose.p_WJ(2, kRightToe)), -0.05);
  }
  // At yaw 0 the person faces +x: the left hip is at +y of the right hip.
  replay.CalcKeyframePose(0, &pose);
  EXPECT_GT(pose.p_WJ(1, kLeftUpLeg), pose.p_WJ(1, 1) + 0.2);
  // The start pose's lowest foot joint is exactly foot_clearance above the floor.
  double min_z = 1e9;
  for (int j : {3, 4, 5, 8, 9, 10}) min_z = std::min(min_z, pose.p_WJ(2, j));
  EXPECT_NEAR(min_z, 0.06, 1e-12);
}

TEST_F(ReplayTest, InterpolationHitsKeyframesAndStaysBetweenThem) {
  HumanReplay replay(S9Walking(), 0, 1.0, ReplayOptions{});
  HumanPose a, b, mid, exact;
  replay.CalcKeyframePose(5, &a);
  replay.CalcPose(5 * 0.04, &exact);
  EXPECT_TRUE(CompareMatrices(exact.p_WJ, a.p_WJ, 1e-12));
  replay.CalcKeyframePose(6, &b);
  replay.CalcPose(5.5 * 0.04, &mid);
  // Bone lengths are preserved by slerp + FK (rigid skeleton at every physics step).
  const Skeleton& s = H36mSkeleton();
  for (int j = 1; j < kNumJoints; ++j) {
    EXPECT_NEAR((mid.p_WJ.col(j) - mid.p_WJ.col(s.parent[j])).norm(), s.p_PJ.col(j).norm(), 1e-9);
  }
  // The midpoint pose is close to the average of its neighbours (25 Hz motion is smooth).
  const double gap = (0.5 * (a.p_WJ + b.p_WJ) - mid.p_WJ).cwiseAbs().maxCoeff();
  const double step = (a.p_WJ - b.p_WJ).cwiseAbs().maxCoeff();
  EXPECT_LT(gap, 0.25 * step + 1e-3);
}

TEST_F(ReplayTest, RootMotionMovesAWalkingPersonHorizontally) {
  ReplayOptions options;
  options.apply_root_motion = true;
  HumanReplay walking(S9Walking(), 400, 4.0, options);
  HumanPose start, end;
  walking.CalcPose(0.0, &start);
  walking.CalcPose(4.0, &end);
  const Eigen::Vector3d moved = end.X_WH.translation() - start.X_WH.translation();
  EXPECT_GT(moved.head<2>().norm(), 1.2);                 // S9 walks at about 0.45 m/s here
  EXPECT_NEAR(moved.z(), 0.0, 1e-12);                     // the vertical component is dropped
  EXPECT_NEAR(end.X_WH.linear().col(1).z(), 1.0, 1e-12);  // archive up stays world up
  // Frozen root: the hips never move.
  HumanReplay frozen(S9Walking(), 0, 4.0, ReplayOptions{});
  frozen.CalcPose(4.0, &end);
  EXPECT_TRUE(
      CompareMatrices(end.X_WH.translation(), Eigen::Vector3d(0, 0, frozen.hip_height()), 1e-12));
}

TEST_F(ReplayTest, MocapBonesSitWhereFkPutsTheJoints) {
  Scene scene;
  ReplayOptions options;
  options.position = Eigen::Vector3d(1.1, -0.3, 0);
  options.yaw = 2.5;
  HumanReplay replay(S9Walking(), 40, 1.0, options);
  HumanPose pose;
  replay.CalcPose(0.37, &pose);
  mjData* d = scene.mutable_data();
  HumanReplay::ApplyToMocap(scene, pose, d);
  mj_forward(scene.model(), d);
  const auto& bones = HumanBones();
  for (size_t i = 0; i < bones.size(); ++i) {
    const int g = scene.index().human_geom[i];
    const Eigen::Vector3d centre(d->geom_xpos + 3 * g);
    const Eigen::Vector3d expected =
        0.5 * (pose.p_WJ.col(bones[i].parent_joint) + pose.p_WJ.col(bones[i].child_joint));
    // 1e-6 m: the archive's Rodrigues matrices are orthonormal only to float32 precision, and
    // MuJoCo normalises the mocap quaternion.
    EXPECT_TRUE(CompareMatrices(centre, expected, 1e-6)) << bones[i].name;
  }
  // Hands: the hand spheres are centred on LeftHand / RightHand.
  for (int j : {kLeftHand, kRightHand}) {
    const std::string name = j == kLeftHand ? "human_left_hand_geom" : "human_right_hand_geom";
    const int g = mj_name2id(scene.model(), mjOBJ_GEOM, name.c_str());
    EXPECT_TRUE(CompareMatrices(Eigen::Vector3d(d->geom_xpos + 3 * g), pose.p_WJ.col(j), 1e-9));
  }
  ExpectNoDataWarnings(d);
}

TEST_F(ReplayTest, TooShortRecordingIsAnInputErrorNamingTheSequence) {
  EXPECT_THAT([] { HumanReplay(S9Walking(), S9Walking().num_frames() - 10, 1.0); },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("S9/walking_1")));
}

}  // namespace
}  // namespace foresight::sim

namespace foresight::sim {
namespace {

// data.speed and data.mirror reach the replay (ReplayedMotion, scenario.h): at speed 2 the
// person at keyframe k stands as the unwarped replay's at keyframe 2k, walking root included;
// mirrored, every joint is the mirror image of its counterpart in the person's own frame.
TEST(ReplayedMotionTest, SpeedAndMirrorReachTheReplay) {
  const Motion clip = ReadMotion(foresight::testing::DataRoot(), {"S9", "walking", 1});
  ReplayOptions options;
  options.apply_root_motion = true;
  options.position = Eigen::Vector3d(1.0, 0.5, 0.0);
  options.yaw = 0.3;
  DataSourceOptions data;
  data.speed = 2.0;
  const HumanReplay normal(clip, 0, 8.0, options);
  const HumanReplay fast(ReplayedMotion(clip, data), 0, 4.0, options);
  HumanPose a, b;
  double walked = 0.0;
  for (int k = 0; k < fast.num_keyframes(); k += 9) {
    normal.CalcKeyframePose(2 * k, &a);
    fast.CalcKeyframePose(k, &b);
    // To the drift of the re-differenced root increments (motion_transform_test.cc).
    ASSERT_LT((a.p_WJ - b.p_WJ).colwise().norm().maxCoeff(), 2e-4) << k;
    walked = std::max(walked, (b.p_WJ.col(0) - options.position).head<2>().norm());
  }
  EXPECT_GT(walked, 1.0);  // m: the check covers a walk, not a pose held in place

  data = {};
  data.mirror = true;
  options.apply_root_motion = false;
  options.yaw = 0.0;
  options.position.setZero();
  const HumanReplay mirrored(ReplayedMotion(clip, data), 0, 2.0, options);
  const HumanReplay plain(clip, 0, 2.0, options);
  plain.CalcKeyframePose(25, &a);
  mirrored.CalcKeyframePose(25, &b);
  // LeftHand (19) and RightHand (27) trade places across the person's sagittal plane: equal
  // heights, equal distances from the hips (to the skeleton's arm asymmetry, 10 um a bone).
  EXPECT_NEAR(b.p_WJ(2, 19), a.p_WJ(2, 27), 3e-5);
  EXPECT_NEAR((b.p_WJ.col(19) - b.p_WJ.col(0)).norm(), (a.p_WJ.col(27) - a.p_WJ.col(0)).norm(),
              3e-5);
  EXPECT_GT(std::abs(a.p_WJ(2, 19) - a.p_WJ(2, 27)), 0.005);  // the hands are not level
}

}  // namespace
}  // namespace foresight::sim
