// Tests src/sim/ik.cc: damped-least-squares IK reaches reachable TCP targets to < 1 mm.
#include "foresight/sim/ik.h"

#include <gtest/gtest.h>

#include <random>

#include "foresight/sim/mujoco_eigen.h"
#include "mujoco_fixture.h"

namespace foresight::sim {
namespace {

constexpr double kReachTolerance = 1e-3;  // m

class IkTest : public testing::MujocoTest {};

TEST_F(IkTest, ReachesTargetsGeneratedFromReachableJointAngles) {
  Scene scene;
  MjDataPtr scratch = scene.MakeScratchData();
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.35);
  const PandaFacts& f = Panda();
  IkOptions options;
  options.tool_axis_down = false;  // arbitrary q gives arbitrary tool axes
  for (int trial = 0; trial < 20; ++trial) {
    PandaVector q_true;
    for (int i = 0; i < kPandaNumJoints; ++i) {
      q_true[i] = std::clamp(f.q_ready[i] + noise(rng), f.q_min[i] + 0.05, f.q_max[i] - 0.05);
    }
    // The target p_WT comes from our own DH kinematics, an independent path from MuJoCo's.
    const Eigen::Vector3d p_WT = kDefaultRobotBase + CalcPandaTcpPosition(q_true);
    const IkResult r = SolveTcpPositionIk(scene, scratch.get(), p_WT, f.q_ready, options);
    EXPECT_TRUE(r.converged) << "trial " << trial << " error " << r.position_error;
    EXPECT_LT(r.position_error, kReachTolerance);
    EXPECT_LT((kDefaultRobotBase + CalcPandaTcpPosition(r.q) - p_WT).norm(), kReachTolerance);
    EXPECT_TRUE((r.q.array() >= f.q_min.array()).all() && (r.q.array() <= f.q_max.array()).all());
  }
}

TEST_F(IkTest, TopDownGraspOverTheTable) {
  Scene scene;
  MjDataPtr scratch = scene.MakeScratchData();
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(0.5, 0.2, 0.95), Eigen::Vector3d(0.5, -0.2, 0.95),
        Eigen::Vector3d(0.35, 0.35, 0.85)}) {
    const IkResult r = SolveTcpPositionIk(scene, scratch.get(), p, Panda().q_ready);
    EXPECT_LT(r.position_error, kReachTolerance);
    EXPECT_LT(r.axis_error, 0.01);  // rad
  }
  // The simulation's own data was not touched.
  EXPECT_EQ(scene.robot_q(), Panda().q_ready);
}

TEST_F(IkTest, UnreachableTargetReportsNotConverged) {
  Scene scene;
  MjDataPtr scratch = scene.MakeScratchData();
  const IkResult r =
      SolveTcpPositionIk(scene, scratch.get(), Eigen::Vector3d(3, 0, 1), Panda().q_ready);
  EXPECT_FALSE(r.converged);
  EXPECT_GT(r.position_error, 1.0);
}

}  // namespace
}  // namespace foresight::sim
