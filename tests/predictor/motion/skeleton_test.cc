// Tests predictor/src/motion/skeleton.cc: the 32-joint table and joint sets of evaluation.md 3.
#include "foresight/predictor/skeleton.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

namespace foresight {
namespace {

TEST(SkeletonTest, TableShapeAndParents) {
  const Skeleton& s = H36mSkeleton();
  ASSERT_EQ(s.num_joints(), kNumJoints);
  ASSERT_EQ(s.name.size(), 32u);
  ASSERT_EQ(s.p_PJ.cols(), 32);
  EXPECT_EQ(s.parent[0], -1);
  for (int j = 1; j < 32; ++j) {
    EXPECT_GE(s.parent[j], 0);
    EXPECT_LT(s.parent[j], j);  // parents first, so FK is one pass
  }
  EXPECT_EQ(s.name[0], "Hips");
  EXPECT_EQ(s.name[14], "Head");
  EXPECT_EQ(s.name[27], "RightHand");
  EXPECT_EQ(s.parent[16], 12);
  EXPECT_EQ(s.parent[24], 12);
  EXPECT_EQ(s.parent[30], 27);
}

TEST(SkeletonTest, OffsetsInMetres) {
  const Skeleton& s = H36mSkeleton();
  EXPECT_DOUBLE_EQ(s.p_PJ(0, 1), -0.132948591);  // joint 1 at x = -132.9 mm
  EXPECT_DOUBLE_EQ(s.p_PJ(1, 2), -0.442894612);
  EXPECT_DOUBLE_EQ(s.p_PJ(2, 4), 0.162767078);
  EXPECT_DOUBLE_EQ(s.p_PJ(1, 11), 0.0001);
  EXPECT_DOUBLE_EQ(s.p_PJ(1, 30), 0.137499922);
  EXPECT_EQ(s.p_PJ.col(0).norm(), 0.0);
  EXPECT_EQ(s.p_PJ.col(20).norm(), 0.0);
  // Each offset lies along one axis.
  for (int j = 0; j < 32; ++j) {
    EXPECT_LE((s.p_PJ.col(j).array() != 0.0).count(), 1) << j;
  }
  // Left and right legs agree to 0.01 mm.
  for (auto [left, right] : LeftRightPairs()) {
    if (left <= 10) {
      EXPECT_NEAR(s.p_PJ.col(left).norm(), s.p_PJ.col(right).norm(), 1e-5) << left;
    }
  }
}

TEST(SkeletonTest, JointSetsPartition) {
  std::set<int> kept(KeptJoints().begin(), KeptJoints().end());
  std::set<int> ignored(IgnoredJoints().begin(), IgnoredJoints().end());
  EXPECT_EQ(kept.size(), 16u);
  EXPECT_EQ(ignored.size(), 16u);
  for (int j = 0; j < 32; ++j) EXPECT_NE(kept.count(j), ignored.count(j)) << j;
  EXPECT_TRUE(std::is_sorted(KeptJoints().begin(), KeptJoints().end()));

  std::set<int> stat(StaticJoints().begin(), StaticJoints().end());
  std::set<int> dyn(DynamicJoints().begin(), DynamicJoints().end());
  EXPECT_EQ(stat.size(), 12u);
  EXPECT_EQ(dyn.size(), 20u);
  for (int j = 0; j < 32; ++j) EXPECT_NE(stat.count(j), dyn.count(j)) << j;
  for (int j : OneAxisJoints()) EXPECT_EQ(dyn.count(j), 1u) << j;
  // Every site (an end point) is static.
  const Skeleton& s = H36mSkeleton();
  for (int j = 0; j < 32; ++j) {
    if (s.name[j] == "Site") {
      EXPECT_EQ(stat.count(j), 1u) << j;
    }
  }
}

TEST(SkeletonTest, LeftRightPairsMirrorNames) {
  const Skeleton& s = H36mSkeleton();
  EXPECT_EQ(LeftRightPairs().size(), 13u);
  for (auto [left, right] : LeftRightPairs()) {
    EXPECT_EQ(s.parent[left] == 0, s.parent[right] == 0);
    const std::string& l = s.name[left];
    const std::string& r = s.name[right];
    if (l == "Site") {
      EXPECT_EQ(r, "Site");
    } else {
      ASSERT_EQ(l.rfind("Left", 0), 0u) << l;
      EXPECT_EQ("Right" + l.substr(4), r);
    }
  }
}

}  // namespace
}  // namespace foresight
