// Tests src/sim/robot_plan.cc against MuJoCo: our FK capsules of the Panda equal the simulated
// geoms at random joint positions (so the controller's plan preview sees the robot MuJoCo
// simulates), and the own-FK IK reaches TCP targets inside the joint limits.
#include "foresight/sim/robot_plan.h"

#include <gtest/gtest.h>

#include <random>

#include "foresight/sim/mujoco_eigen.h"
#include "mujoco_fixture.h"

namespace foresight::sim {
namespace {

using Eigen::Vector3d;

class RobotPlanTest : public testing::MujocoTest {};

TEST_F(RobotPlanTest, OwnFkCapsulesMatchTheSimulatedGeoms) {
  SceneOptions options;
  options.p_WR = Vector3d(0.1, -0.2, 0.75);
  Scene scene(options);
  const mjModel* m = scene.model();
  const mjData* d = scene.data();
  const RobotCapsuleModel model(Eigen::Isometry3d(Eigen::Translation3d(options.p_WR)));
  std::mt19937 rng(2);
  const PandaFacts& f = Panda();
  for (int trial = 0; trial < 20; ++trial) {
    PandaVector q;
    for (int j = 0; j < kPandaNumJoints; ++j) {
      q[j] = std::uniform_real_distribution<double>(f.q_min[j], f.q_max[j])(rng);
    }
    scene.SetRobotState(q);
    mj_forward(m, scene.mutable_data());
    std::vector<Capsule> ours;
    model.CalcCapsules(q, &ours);
    const auto& geoms = scene.index().robot_geom;
    ASSERT_EQ(ours.size(), geoms.size());
    for (size_t i = 0; i < geoms.size(); ++i) {
      const int g = geoms[i];
      const Vector3d c = PositionFromMj(d->geom_xpos + 3 * g);
      const Vector3d z = RotationFromMjMat(d->geom_xmat + 9 * g).col(2);
      const double half = m->geom_size[3 * g + 1];
      // MuJoCo may orient a fromto capsule either way along its axis.
      const Vector3d a = c - half * z, b = c + half * z;
      const double same = std::max((a - ours[i].p0).norm(), (b - ours[i].p1).norm());
      const double swapped = std::max((b - ours[i].p0).norm(), (a - ours[i].p1).norm());
      EXPECT_LT(std::min(same, swapped), 1e-9) << PandaCapsules()[i].name;
      EXPECT_NEAR(m->geom_size[3 * g], ours[i].radius, 1e-12);
    }
    EXPECT_LT(
        (model.CalcTcpPosition(q) - PositionFromMj(d->site_xpos + 3 * scene.index().robot_tcp_site))
            .norm(),
        1e-9);
  }
}

TEST(OwnFkIkTest, ReachesTargetsInsideTheLimits) {
  const RobotCapsuleModel model(Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.75)));
  for (const Vector3d& target :
       {Vector3d(0.45, 0.25, 0.85), Vector3d(0.4, -0.3, 1.05), Vector3d(0.55, 0.0, 1.0)}) {
    const auto q = SolveTcpIkOwnFk(model, target, Panda().q_ready);
    ASSERT_TRUE(q.has_value());
    EXPECT_TRUE(IsWithinJointLimits(*q));
    EXPECT_LT((model.CalcTcpPosition(*q) - target).norm(), 1e-3);
  }
  // Out of reach (2 m away): no solution rather than a wrong one.
  EXPECT_FALSE(SolveTcpIkOwnFk(model, Vector3d(2.0, 0, 0.8), Panda().q_ready).has_value());
}

}  // namespace
}  // namespace foresight::sim
