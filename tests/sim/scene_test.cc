// Tests src/sim/scene.cc, panda.cc and humanoid.cc: the generated work cell compiles, the human
// capsules are the skeleton's bones, our Panda DH kinematics equals MuJoCo's, and the limits and
// masses are those of safety.md 9.1.
#include "foresight/sim/scene.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <random>

#include "common/test_util.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/predictor/skeleton.h"
#include "foresight/sim/humanoid.h"
#include "foresight/sim/mujoco_eigen.h"
#include "foresight/sim/panda.h"
#include "mujoco_fixture.h"

namespace foresight::sim {
namespace {

using foresight::testing::CompareMatrices;
using ::testing::HasSubstr;

constexpr double kFkTolerance = 1e-9;      // m and rad (MJCF numbers carry 12 digits)
constexpr double kLengthTolerance = 1e-9;  // m

class SceneTest : public testing::MujocoTest {};

TEST_F(SceneTest, WorkCellCompilesWithNamedParts) {
  Scene scene;
  const mjModel* m = scene.model();
  EXPECT_EQ(m->nu, 2 * kPandaNumJoints);
  EXPECT_EQ(m->njnt, kPandaNumJoints);
  EXPECT_EQ(m->nmocap, static_cast<int>(HumanBones().size()));
  EXPECT_GE(mj_name2id(m, mjOBJ_CAMERA, "overview"), 0);
  EXPECT_GE(mj_name2id(m, mjOBJ_CAMERA, "side"), 0);
  EXPECT_GE(mj_name2id(m, mjOBJ_GEOM, "floor"), 0);
  EXPECT_GE(mj_name2id(m, mjOBJ_GEOM, "table_top"), 0);
  EXPECT_GE(m->nlight, 1);
  EXPECT_EQ(m->opt.timestep, 0.002);
  // Stepping at rest for a while stays at rest and warning-free (gravity compensation on).
  mjData* d = scene.mutable_data();
  for (int i = 0; i < 500; ++i) {
    scene.ApplyGravityCompensation();
    mj_step(m, d);
  }
  EXPECT_TRUE(CompareMatrices(scene.robot_q(), Panda().q_ready, 1e-4));
  ExpectNoDataWarnings(d);
}

TEST_F(SceneTest, BadMjcfIsAnInputErrorWithMuJoCosMessage) {
  EXPECT_THAT(
      [] {
        CompileMjcf("<mujoco><worldbody><geom type='nonsense'/></worldbody></mujoco>", "bad.xml");
      },
      ::testing::ThrowsMessage<InputError>(HasSubstr("bad.xml: MuJoCo:")));
}

TEST_F(SceneTest, InvalidOptionsAreRejected) {
  SceneOptions options;
  options.timestep = -1;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("timestep"));
  EXPECT_THROW(Scene{options}, std::invalid_argument);
}

TEST_F(SceneTest, HumanCapsuleLengthsAreBoneLengths) {
  Scene scene;
  const mjModel* m = scene.model();
  const Skeleton& skeleton = H36mSkeleton();
  const auto& bones = HumanBones();
  for (size_t i = 0; i < bones.size(); ++i) {
    const int g = scene.index().human_geom[i];
    SCOPED_TRACE(bones[i].name);
    EXPECT_DOUBLE_EQ(m->geom_size[3 * g], bones[i].radius);
    if (bones[i].child_joint == bones[i].parent_joint) {
      EXPECT_EQ(m->geom_type[g], mjGEOM_SPHERE);
      continue;
    }
    ASSERT_EQ(m->geom_type[g], mjGEOM_CAPSULE);
    // MuJoCo stores the half length of the cylinder part in size[1].
    const double bone_length = skeleton.p_PJ.col(bones[i].child_joint).norm();
    EXPECT_NEAR(2 * m->geom_size[3 * g + 1], bone_length, kLengthTolerance);
    // The capsule starts at P's origin: its centre is half the offset from the body origin.
    const Eigen::Vector3d centre(m->geom_pos + 3 * g);
    EXPECT_TRUE(CompareMatrices(centre, 0.5 * skeleton.p_PJ.col(bones[i].child_joint), 1e-9));
  }
}

TEST_F(SceneTest, HumanRadiiFollowTheSafetyTable) {
  // safety.md 1.2: torso 0.22, upper arm 0.10, forearm 0.066, hand 0.10, thigh 0.09, shank 0.07,
  // foot 0.06, head 0.12.
  for (const HumanBone& bone : HumanBones()) {
    const std::map<std::string, double> expected = {
        {"torso", 0.22}, {"upper_arm", 0.10}, {"forearm", 0.066}, {"hand", 0.10},
        {"thigh", 0.09}, {"shank", 0.07},     {"foot", 0.06},     {"head", 0.12}};
    if (expected.count(bone.part)) {
      EXPECT_EQ(bone.radius, expected.at(bone.part)) << bone.name;
    }
  }
}

TEST_F(SceneTest, HumanNeverCollidesWithWorldOnlyWithRobot) {
  Scene scene;
  const mjModel* m = scene.model();
  auto collide = [&](int a, int b) {
    return (m->geom_contype[a] & m->geom_conaffinity[b]) ||
           (m->geom_contype[b] & m->geom_conaffinity[a]);
  };
  const int floor = mj_name2id(m, mjOBJ_GEOM, "floor");
  const int table = mj_name2id(m, mjOBJ_GEOM, "table_top");
  for (int h : scene.index().human_geom) {
    EXPECT_FALSE(collide(h, floor));
    EXPECT_FALSE(collide(h, table));
    for (int h2 : scene.index().human_geom) EXPECT_FALSE(collide(h, h2));
    for (int r : scene.index().robot_geom) EXPECT_TRUE(collide(h, r));
  }
  for (int r : scene.index().robot_geom) {
    EXPECT_FALSE(collide(r, floor));
    for (int r2 : scene.index().robot_geom) EXPECT_FALSE(collide(r, r2));
  }
}

TEST_F(SceneTest, PandaDhKinematicsMatchesMujoco) {
  SceneOptions options;
  options.p_WR = Eigen::Vector3d(0.1, -0.2, 0.8);
  options.yaw_WR = 0.3;
  Scene scene(options);
  const mjModel* m = scene.model();
  mjData* d = scene.mutable_data();
  Eigen::Isometry3d X_WR = Eigen::Isometry3d::Identity();
  X_WR.translate(options.p_WR);
  X_WR.rotate(Eigen::AngleAxisd(options.yaw_WR, Eigen::Vector3d::UnitZ()));
  std::mt19937 rng(7);
  const PandaFacts& f = Panda();
  for (int trial = 0; trial < 20; ++trial) {
    PandaVector q;
    for (int i = 0; i < kPandaNumJoints; ++i) {
      q[i] = std::uniform_real_distribution<double>(f.q_min[i], f.q_max[i])(rng);
    }
    scene.SetRobotState(q);
    mj_kinematics(m, d);
    const auto X_RL = CalcPandaLinkPoses(q);
    for (int l = 0; l < kPandaNumLinkFrames; ++l) {
      const Eigen::Isometry3d X_WL = BodyPoseFromMj(d, scene.index().robot_link_body[l]);
      const Eigen::Isometry3d expected = X_WR * X_RL[l];
      EXPECT_TRUE(CompareMatrices(X_WL.matrix(), expected.matrix(), kFkTolerance))
          << "link " << l << " trial " << trial;
    }
    // Flange: 0.107 m along z7; TCP: 0.1034 m further along z of the hand.
    const Eigen::Isometry3d X_RF = CalcPandaFlangePose(q);
    EXPECT_TRUE(
        CompareMatrices(X_RF.translation(), X_RL[7] * Eigen::Vector3d(0, 0, 0.107), kFkTolerance));
    const Eigen::Vector3d p_WT(d->site_xpos + 3 * scene.index().robot_tcp_site);
    EXPECT_TRUE(CompareMatrices(p_WT, X_WR * CalcPandaTcpPosition(q), kFkTolerance));
    EXPECT_NEAR((CalcPandaTcpPosition(q) - X_RF.translation()).norm(), 0.1034, 1e-12);
  }
}

TEST_F(SceneTest, PandaDhAtZeroIsTheKnownStretchedPose) {
  // Closed form at q = 0 (safety.md 9.1 table): the arm stands straight up with the elbow and
  // wrist offsets; flange at x = 0.088, z = 0.333 + 0.316 + 0.384 - 0.107.
  const Eigen::Vector3d p_RF = CalcPandaFlangePose(PandaVector::Zero()).translation();
  EXPECT_TRUE(
      CompareMatrices(p_RF, Eigen::Vector3d(0.088, 0, 0.333 + 0.316 + 0.384 - 0.107), 1e-12));
}

TEST_F(SceneTest, PandaLimitsAndMassesAreTheTable) {
  Scene scene;
  const mjModel* m = scene.model();
  const double q_min[] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
  const double q_max[] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
  const double mass[] = {4.97, 0.65, 3.23, 3.59, 1.23, 1.67, 0.74};
  for (int i = 0; i < kPandaNumJoints; ++i) {
    const int j = scene.index().robot_joint[i];
    EXPECT_TRUE(m->jnt_limited[j]);
    EXPECT_DOUBLE_EQ(m->jnt_range[2 * j], q_min[i]);
    EXPECT_DOUBLE_EQ(m->jnt_range[2 * j + 1], q_max[i]);
    EXPECT_NEAR(m->body_mass[scene.index().robot_link_body[i + 1]], mass[i], 1e-9);
    const int a = scene.index().robot_position_actuator[i];
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * a], q_min[i]);
  }
  EXPECT_NEAR(m->body_mass[scene.index().robot_link_body[8]], Panda().hand_mass, 1e-9);
}

TEST_F(SceneTest, ServosTrackAMovingCommandTightly) {
  // A smooth 0.5 rad, 2 s sinusoid on every joint around q_ready, with velocity feed-forward:
  // the tracking error stays small (position servo plus velocity servo and gravity compensation).
  Scene scene;
  const mjModel* m = scene.model();
  mjData* d = scene.mutable_data();
  const PandaVector q0 = Panda().q_ready;
  double max_error = 0;
  for (int k = 0; k < 1500; ++k) {
    const double t = d->time, w = 2 * M_PI / 2.0;
    const double s = 0.25 * (1 - std::cos(w * t)), ds = 0.25 * w * std::sin(w * t);
    scene.SetRobotCommand(q0 + s * PandaVector::Ones(), ds * PandaVector::Ones());
    scene.ApplyGravityCompensation();
    mj_step(m, d);
    const double t1 = d->time;
    const PandaVector q_ref = q0 + 0.25 * (1 - std::cos(w * t1)) * PandaVector::Ones();
    if (k > 50) max_error = std::max(max_error, (scene.robot_q() - q_ref).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(max_error, 0.01);  // rad
  ExpectNoDataWarnings(d);
}

TEST_F(SceneTest, ModelsFolderHoldsTheGeneratedMjcf) {
  const std::filesystem::path models = std::filesystem::path(FORESIGHT_MODELS_DIR);
  const bool update = std::getenv("FORESIGHT_UPDATE_MODELS") != nullptr &&
                      std::string(std::getenv("FORESIGHT_UPDATE_MODELS")) == "1";
  for (const auto& [name, xml] : MakeModelFiles()) {
    SCOPED_TRACE(name);
    MjModelPtr model = CompileMjcf(xml, name);  // every file compiles on its own
    ASSERT_NE(model, nullptr);
    if (update) WriteFileAtomically(models / name, xml);
    ASSERT_TRUE(std::filesystem::exists(models / name))
        << "run this test with FORESIGHT_UPDATE_MODELS=1 to write models/" << name;
    EXPECT_EQ(ReadFile(models / name), xml)
        << "models/" << name << " is stale: rerun this test with FORESIGHT_UPDATE_MODELS=1";
  }
}

}  // namespace
}  // namespace foresight::sim
