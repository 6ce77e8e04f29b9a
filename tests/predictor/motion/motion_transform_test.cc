// Tests predictor/src/motion/motion_transform.cc on a real clip (S9 walking 1): the time warp
// keeps the recording's path (joint positions and the integrated root at warped times), the
// mirror is a reflection of the whole body in the sagittal plane, and both keep bone lengths.
#include "foresight/predictor/motion_transform.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "common/test_util.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/root_trajectory.h"
#include "foresight/predictor/rotation.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {
namespace {

using testing::DataRoot;

const Motion& Walking() {
  static const Motion motion = ReadMotion(DataRoot(), {"S9", "walking", 1});
  return motion;
}

/// Joint positions of one archive frame in the root frame; with_root: the frame's root rotation
/// (an increment over the frame before, so not comparable across a warp) applied too.
Eigen::Matrix3Xd Positions(const Motion& m, int frame, bool with_root = false) {
  KinematicsOptions options;
  options.apply_root_rotation = with_root;
  return CalcJointPositionsFromArchiveFrame(H36mSkeleton(), m.values.col(frame), options);
}

/// The length of the root's path [m].
double PathLength(const RootTrajectory& root) {
  double length = 0.0;
  for (int i = 1; i < root.size(); ++i) length += (root.position[i] - root.position[i - 1]).norm();
  return length;
}

// The root is re-differenced into per-frame increments that IntegrateRootTrajectory turns back
// through MA's exp-map (orthonormal to ~1e-7, rotation.h), so its path drifts by that much per
// frame (about 1e-7): up to 1e-4 rad and 1e-4 m over this clip (0.1 mm: far below what a
// replay can show).
constexpr double kRootTolerance = 2e-4;

/// Geodesic angle between two rotations [rad].
double Angle(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return Eigen::AngleAxisd(A.transpose() * B).angle();
}

TEST(WarpMotionTest, FrameCountAndRange) {
  const Motion& m = Walking();
  const int T = m.num_frames();
  EXPECT_EQ(WarpMotion(m, 2.0).num_frames(), (T - 1) / 2 + 1);
  EXPECT_EQ(WarpMotion(m, 0.5).num_frames(), 2 * (T - 1) + 1);
  EXPECT_EQ(WarpMotion(m, 1.25).num_frames(), static_cast<int>(std::floor((T - 1) / 1.25)) + 1);
  EXPECT_TRUE(WarpMotion(m, 1.0).values == m.values);
  EXPECT_THROW(WarpMotion(m, 0.2), std::invalid_argument);
  EXPECT_THROW(WarpMotion(m, 4.5), std::invalid_argument);
  EXPECT_THROW(WarpMotion(m, std::nan("")), std::invalid_argument);
}

// Faster: warped frame i is the original's frame 2i, joints exactly and the root's integrated
// path (heading and position) to rounding of the re-differenced increments.
TEST(WarpMotionTest, DoubleSpeedKeepsThePathAtWarpedTimes) {
  const Motion& m = Walking();
  const Motion fast = WarpMotion(m, 2.0);
  const int n = fast.num_frames();
  for (int i = 0; i < n; i += 37) {
    EXPECT_TRUE(fast.values.col(i).tail(93) == m.values.col(2 * i).tail(93)) << i;
  }
  const RootTrajectory a = IntegrateRootTrajectory(m.values, 0, 2 * (n - 1));
  const RootTrajectory b = IntegrateRootTrajectory(fast.values, 0, n - 1);
  ASSERT_EQ(b.size(), n);
  // The walk covers metres: the check is not trivially met by a standing root.
  EXPECT_GT(PathLength(a), 10.0);
  for (int i = 0; i < n; ++i) {
    ASSERT_NEAR(b.heading[i], a.heading[2 * i], kRootTolerance) << i;
    ASSERT_LT((b.position[i] - a.position[2 * i]).norm(), kRootTolerance) << i;
  }
}

// Slower: even frames are the original's; odd ones lie halfway, each joint rotation at the
// geodesic midpoint of its neighbours and the joints near the midpoint of their positions.
TEST(WarpMotionTest, HalfSpeedInterpolatesBetweenFrames) {
  const Motion& m = Walking();
  const Motion slow = WarpMotion(m, 0.5);
  double worst_position = 0.0;
  for (int f = 100; f < 400; f += 7) {
    EXPECT_TRUE(slow.values.col(2 * f).tail(93) == m.values.col(f).tail(93));
    for (int j = 1; j < kNumJoints; ++j) {
      const auto rotation = [&](const Motion& motion, int frame) {
        return ExactExpmapToRotation(motion.values.col(frame).segment<3>(3 + 3 * j));
      };
      const Eigen::Matrix3d A = rotation(m, f), B = rotation(m, f + 1);
      const Eigen::Matrix3d mid = rotation(slow, 2 * f + 1);
      EXPECT_NEAR(Angle(A, mid), Angle(mid, B), 1e-9) << f << " " << j;
      EXPECT_NEAR(Angle(A, mid) + Angle(mid, B), Angle(A, B), 1e-9) << f << " " << j;
    }
    const Eigen::Matrix3Xd expected = 0.5 * (Positions(m, f) + Positions(m, f + 1));
    worst_position = std::max(worst_position,
                              (Positions(slow, 2 * f + 1) - expected).colwise().norm().maxCoeff());
  }
  EXPECT_LT(worst_position, 0.002);  // m: 20 ms of walking bends a path by less than 2 mm
  const RootTrajectory a = IntegrateRootTrajectory(m.values, 0, 400);
  const RootTrajectory b = IntegrateRootTrajectory(slow.values, 0, 800);
  for (int f = 0; f <= 400; f += 10) {
    ASSERT_NEAR(b.heading[2 * f], a.heading[f], kRootTolerance) << f;
    ASSERT_LT((b.position[2 * f] - a.position[f]).norm(), kRootTolerance) << f;
  }
}

TEST(MirrorMotionTest, ReflectsTheBodyInTheSagittalPlane) {
  const Motion& m = Walking();
  const Motion mirrored = MirrorMotion(m);
  ASSERT_EQ(mirrored.num_frames(), m.num_frames());
  EXPECT_TRUE(MirrorMotion(mirrored).values == m.values);  // an involution
  int mirror[kNumJoints];
  for (int j = 0; j < kNumJoints; ++j) mirror[j] = j;
  for (const auto& [left, right] : LeftRightPairs()) {
    mirror[left] = right;
    mirror[right] = left;
  }
  const Eigen::Matrix3d M = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  for (int f = 0; f < m.num_frames(); f += 101) {
    const Eigen::Matrix3Xd p = Positions(m, f, true), q = Positions(mirrored, f, true);
    for (int j : KeptJoints()) {
      // Up to the skeleton's own left/right differences: its arm bones differ by up to 10 um.
      ASSERT_LT((q.col(j) - M * p.col(mirror[j])).norm(), 3e-5) << f << " " << j;
    }
    // Not trivially symmetric: the person's left and right hands are apart in this frame.
    EXPECT_GT((p.col(19) - M * p.col(27)).norm(), 0.01);
  }
  // The root path is mirrored too: the walk's x changes sign, its z (forward) does not.
  const RootTrajectory a = IntegrateRootTrajectory(m.values, 0, m.num_frames() - 1);
  const RootTrajectory b = IntegrateRootTrajectory(mirrored.values, 0, m.num_frames() - 1);
  for (int f = 0; f < a.size(); f += 50) {
    ASSERT_NEAR(b.position[f].x(), -a.position[f].x(), 1e-9) << f;
    ASSERT_NEAR(b.position[f].y(), a.position[f].y(), 1e-9) << f;
    ASSERT_NEAR(b.heading[f], -a.heading[f], 1e-9) << f;
  }
}

}  // namespace
}  // namespace foresight
