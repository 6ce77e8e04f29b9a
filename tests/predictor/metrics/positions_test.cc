// Tests predictor/src/metrics/positions.cc: the row-major layout of PositionSamples and
// PositionTrajectory, the frame gather, and building them from 32-joint skeleton positions.
#include <gtest/gtest.h>

#include <vector>

#include "foresight/predictor/metrics.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {
namespace {

TEST(PositionSamplesTest, RowMajorLayout) {
  PositionSamples samples(2, 3, 4);
  EXPECT_EQ(samples.size(), 2u * 3 * 4 * 3);
  samples(1, 2, 3, 1) = 5.0;
  EXPECT_EQ(samples.data()[((1 * 3 + 2) * 4 + 3) * 3 + 1], 5.0);
  EXPECT_EQ(samples.sample(1), samples.data() + 3 * 4 * 3);
  PositionTrajectory truth(3, 4);
  truth(2, 1, 2) = -1.0;
  EXPECT_EQ(truth.data()[(2 * 4 + 1) * 3 + 2], -1.0);
  EXPECT_THROW(PositionSamples(-1, 2, 2), std::invalid_argument);
  EXPECT_THROW(PositionTrajectory(2, -2), std::invalid_argument);
}

/// p_HJ[t] (3 x 32) whose entry (c, j) encodes sample, frame, joint and coordinate.
Eigen::Matrix3Xd CodedFrame(int s, int t) {
  Eigen::Matrix3Xd p(3, kNumJoints);
  for (int j = 0; j < kNumJoints; ++j) {
    for (int c = 0; c < 3; ++c) p(c, j) = 1000.0 * s + 100.0 * t + 3.0 * j + c;
  }
  return p;
}

TEST(MakePositionSamplesTest, KeepsTheKeptJointsInOrder) {
  std::vector<std::vector<Eigen::Matrix3Xd>> p_HJ(2);
  for (int s = 0; s < 2; ++s) {
    for (int t = 0; t < 3; ++t) p_HJ[s].push_back(CodedFrame(s, t));
  }
  const PositionSamples samples = MakePositionSamples(p_HJ);
  ASSERT_EQ(samples.num_samples(), 2);
  ASSERT_EQ(samples.num_frames(), 3);
  ASSERT_EQ(samples.num_joints(), kNumKeptPositions);
  const std::span<const int> kept = KeptJoints();
  ASSERT_EQ(kept[0], 1);  // position 0 is joint 1 and position 3 joint 6: the hips
  ASSERT_EQ(kept[3], 6);
  for (int s = 0; s < 2; ++s) {
    for (int t = 0; t < 3; ++t) {
      for (int p = 0; p < kNumKeptPositions; ++p) {
        for (int c = 0; c < 3; ++c) {
          EXPECT_EQ(samples(s, t, p, c), 1000.0 * s + 100.0 * t + 3.0 * kept[p] + c);
        }
      }
    }
  }
  const PositionTrajectory truth = MakePositionTrajectory(p_HJ[1]);
  EXPECT_EQ(truth(2, 5, 1), 1000.0 + 200.0 + 3.0 * kept[5] + 1);

  const std::vector<int> two = {0, 31};
  const PositionTrajectory picked = MakePositionTrajectory(p_HJ[0], two);
  EXPECT_EQ(picked.num_joints(), 2);
  EXPECT_EQ(picked(1, 1, 2), 100.0 + 93.0 + 2);

  p_HJ[1].pop_back();
  EXPECT_THROW(MakePositionSamples(p_HJ), std::invalid_argument);
  const std::vector<int> bad = {32};
  EXPECT_THROW(MakePositionTrajectory(p_HJ[0], bad), std::invalid_argument);
}

}  // namespace
}  // namespace foresight
