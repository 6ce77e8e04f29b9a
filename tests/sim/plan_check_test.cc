// Tests src/sim/plan_check.cc and the region pieces it relies on: the window distance against a
// brute-force union of every step's regions (exact below the threshold, a lower bound above),
// the reachable-set growth past the last step, the re-timing of the plan against a hand
// integration, the 3.4 check on the Panda's plan, and that the regions of safety.md 3.2 contain
// the Gaussian's 95 % ball.
#include "foresight/sim/plan_check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "foresight/predictor/skeleton.h"
#include "foresight/sim/panda.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/robot_plan.h"

namespace foresight::sim {
namespace {

using Eigen::Vector3d;

HumanOccupancy RandomOccupancy(std::mt19937* rng, int num_steps) {
  std::uniform_real_distribution<double> pos(-1.0, 1.0), rad(0.05, 0.3), step(-0.05, 0.05);
  HumanOccupancy human;
  human.t_observed = 0.3;
  human.step_dt = 0.04;
  for (int p = 0; p < kNumHumanParts; ++p) {
    const Vector3d a(pos(*rng), pos(*rng), pos(*rng));
    human.current.push_back({a, a + Vector3d(0, 0, 0.2), rad(*rng)});
  }
  std::vector<Capsule> previous = human.current;
  for (int k = 1; k <= num_steps; ++k) {
    std::vector<Capsule> parts;
    for (const Capsule& c : previous) {
      const Vector3d d(step(*rng), step(*rng), step(*rng));
      parts.push_back({c.p0 + d, c.p1 + 1.3 * d, c.radius + 0.01});
    }
    human.predicted.push_back(parts);
    previous = parts;
  }
  return human;
}

// The union by brute force: every region of every step in the window.
double BruteForce(const RegionTimeline& regions, std::span<const Capsule> robot, double t_a,
                  double t_b) {
  double best = std::numeric_limits<double>::infinity();
  for (const Capsule& c : regions.WindowRegions(t_a, t_b)) {
    for (const Capsule& r : robot) best = std::min(best, CalcCapsuleDistance(r, c).distance);
  }
  return best;
}

TEST(RegionTimelineTest, WindowDistanceIsTheUnionsExactlyBelowTheThreshold) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(-1.5, 1.5), time(0.3, 2.5), len(0.0, 0.6);
  PlanCheckOptions options;
  int bounded = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const HumanOccupancy human = RandomOccupancy(&rng, 50);
    const RegionTimeline regions(human, options);
    std::vector<Capsule> robot;
    for (int i = 0; i < 5; ++i) {
      robot.push_back(
          {Vector3d(pos(rng), pos(rng), pos(rng)), Vector3d(pos(rng), pos(rng), pos(rng)), 0.06});
    }
    const double t_a = time(rng);
    const double t_b = t_a + len(rng);
    const double brute = BruteForce(regions, robot, t_a, t_b);
    const double inf = std::numeric_limits<double>::infinity();
    EXPECT_NEAR(regions.CalcWindowDistance(robot, t_a, t_b, inf), brute, 1e-12);
    const double enough = brute + (trial % 2 == 0 ? -0.05 : 0.05);
    const double d = regions.CalcWindowDistance(robot, t_a, t_b, enough);
    EXPECT_LE(d, brute + 1e-12);  // never more than the truth
    if (brute < enough) {
      EXPECT_NEAR(d, brute, 1e-12);
    } else {
      EXPECT_GE(d, enough - 1e-12);
      if (d < brute - 1e-9) ++bounded;
    }
  }
  EXPECT_GT(bounded, 0);  // the bound did save work in some cases
}

TEST(RegionTimelineTest, ObservedPoseGetsSensingAndMotionMargins) {
  std::mt19937 rng(4);
  const HumanOccupancy human = RandomOccupancy(&rng, 3);
  PlanCheckOptions options;
  options.human_uncertainty = 0.03;
  const RegionTimeline regions(human, options);
  for (int p = 0; p < kNumHumanParts; ++p) {
    const Capsule& c0 = human.current[p];
    const Capsule& c1 = human.predicted[0][p];
    const double motion = std::max((c1.p0 - c0.p0).norm(), (c1.p1 - c0.p1).norm());
    EXPECT_NEAR(regions.step(0)[p].radius, c0.radius + 0.03 + 0.5 * motion, 1e-12);
    EXPECT_EQ(regions.step(2)[p].radius, human.predicted[1][p].radius);
  }
  EXPECT_EQ(regions.last_step(), 3);
}

// A window's ends between two steps take the regions interpolated there, not the whole steps
// around them: a sphere moving 0.1 m per 40 ms step along x.
TEST(RegionTimelineTest, WindowEndsBetweenStepsAreInterpolated) {
  HumanOccupancy human;
  human.t_observed = 0.0;
  human.step_dt = 0.04;
  const Capsule far{Vector3d(5, 5, 5), Vector3d(5, 5, 5), 0.1};
  human.current.assign(kNumHumanParts, far);
  human.current[0] = Capsule{Vector3d::Zero(), Vector3d::Zero(), 0.05};
  for (int j = 1; j <= 10; ++j) {
    human.predicted.push_back(std::vector<Capsule>(kNumHumanParts, far));
    human.predicted.back()[0] = Capsule{Vector3d(0.1 * j, 0, 0), Vector3d(0.1 * j, 0, 0), 0.05};
  }
  PlanCheckOptions options;
  options.human_uncertainty = 0.0;
  const RegionTimeline regions(human, options);
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<Capsule> ahead = {{Vector3d(1, 0, 0), Vector3d(1, 0, 0), 0.0}};
  const std::vector<Capsule> behind = {{Vector3d(-1, 0, 0), Vector3d(-1, 0, 0), 0.0}};
  // Window [0.05, 0.09] s: steps 1.25 to 2.25, the sphere's centre from 0.125 to 0.225 m.
  EXPECT_NEAR(regions.CalcWindowDistance(ahead, 0.05, 0.09, inf), 1 - 0.225 - 0.05, 1e-12);
  EXPECT_NEAR(regions.CalcWindowDistance(behind, 0.05, 0.09, inf), 1.125 - 0.05, 1e-12);
  // On the steps exactly: the steps themselves.
  EXPECT_NEAR(regions.CalcWindowDistance(ahead, 0.04, 0.12, inf), 1 - 0.3 - 0.05, 1e-12);
  // Within one interval: both ends interpolated.
  EXPECT_NEAR(regions.CalcWindowDistance(ahead, 0.05, 0.07, inf), 1 - 0.175 - 0.05, 1e-12);
  EXPECT_NEAR(regions.CalcWindowDistance(behind, 0.05, 0.07, inf), 1.125 - 0.05, 1e-12);
  // What the window draws is what it checks.
  EXPECT_NEAR(BruteForce(regions, ahead, 0.05, 0.09), 1 - 0.225 - 0.05, 1e-12);
}

TEST(RegionTimelineTest, PastTheLastStepRegionsGrowAtTheHumanSpeed) {
  HumanOccupancy human;
  human.t_observed = 1.0;
  const Capsule far{Vector3d(5, 5, 5), Vector3d(5, 5, 5), 0.1};
  human.current.assign(kNumHumanParts, far);
  human.predicted.assign(2, std::vector<Capsule>(kNumHumanParts, far));
  human.predicted[1][0] = Capsule{Vector3d(1, 0, 0), Vector3d(1, 0, 0), 0.1};  // t = 1.08
  PlanCheckOptions options;
  options.human_speed = 2.0;
  const RegionTimeline regions(human, options);
  const std::vector<Capsule> robot = {{Vector3d::Zero(), Vector3d::Zero(), 0.0}};
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_NEAR(regions.CalcWindowDistance(robot, 1.0, 1.08, inf), 0.9, 1e-12);
  // 0.2 s past the last step: 0.4 m more.
  EXPECT_NEAR(regions.CalcWindowDistance(robot, 1.0, 1.28, inf), 0.5, 1e-12);
}

TEST(RegionTimelineTest, RejectsMalformedOccupancy) {
  HumanOccupancy human;
  human.current.resize(3);
  EXPECT_THROW(RegionTimeline(human, PlanCheckOptions{}), std::invalid_argument);
  human.current.resize(kNumHumanParts);
  human.predicted.assign(2, std::vector<Capsule>(5));
  EXPECT_THROW(RegionTimeline(human, PlanCheckOptions{}), std::invalid_argument);
}

const Eigen::Isometry3d kX_WR(Eigen::Translation3d(0.0, 0.0, 0.75));

Trajectory MakeTask(const RobotCapsuleModel& model) {
  const auto q_a = SolveTcpIkOwnFk(model, Vector3d(0.45, 0.25, 0.85), Panda().q_ready);
  const auto q_b = SolveTcpIkOwnFk(model, Vector3d(0.45, -0.25, 0.85), *q_a);
  EXPECT_TRUE(q_a && q_b);
  return Trajectory(*q_a, {*q_a, *q_b}, TrajectoryOptions::ForPanda(0.5));
}

TEST(PlanPreviewTest, RetimingMatchesAHandIntegration) {
  const RobotCapsuleModel model(kX_WR);
  Trajectory trajectory = MakeTask(model);
  // Slow to alpha = 0.2 (braking is fast), then ask for 1: alpha ramps at 0.5/s.
  for (int i = 0; i < 100; ++i) trajectory.Advance(0.2, 0.01);
  ASSERT_NEAR(trajectory.path_speed(), 0.2, 1e-12);
  const PlanPreview plan(trajectory, model);
  const RetimedPlan r = plan.Retime(1.0, 0.04, 60);
  const double s0 = trajectory.path_time();
  for (int k = 0; k < 60; ++k) {
    const double t = 0.04 * k;
    const double ramp = 1.6;  // (1 - 0.2) / 0.5
    const double alpha = t < ramp ? 0.2 + 0.5 * t : 1.0;
    const double s =
        t < ramp ? s0 + 0.2 * t + 0.25 * t * t : s0 + 0.2 * ramp + 0.25 * ramp * ramp + (t - ramp);
    EXPECT_NEAR(r.alpha[k], alpha, 1e-12) << k;
    EXPECT_NEAR(r.path_time[k], s, 1e-12) << k;
  }
  // Re-timing agrees with what Advance does at the same command, to the first-order term of
  // Advance's explicit step (alpha rate * dt^2 / 2 per control step while ramping).
  Trajectory copy = trajectory;
  for (int i = 0; i < 4; ++i) copy.Advance(1.0, 0.01);
  EXPECT_NEAR(copy.path_time(), r.path_time[1], 4 * 0.5 * 0.5 * 0.01 * 0.01 + 1e-12);
}

TEST(PlanPreviewTest, PathSpeedBoundsTheCapsuleEndPoints) {
  const RobotCapsuleModel model(kX_WR);
  const Trajectory trajectory = MakeTask(model);
  const PlanPreview plan(trajectory, model);
  std::vector<Capsule> a, b;
  for (double s = 0.05; s < 1.0; s += 0.1) {
    const double h = 1e-6;
    plan.CalcCapsules(s, &a);
    plan.CalcCapsules(s + h, &b);
    double fastest = 0.0;
    for (size_t i = 0; i < a.size(); ++i) {
      fastest = std::max({fastest, (b[i].p0 - a[i].p0).norm() / h, (b[i].p1 - a[i].p1).norm() / h});
    }
    EXPECT_NEAR(plan.CalcMaxPointPathSpeed(s), fastest, 1e-3 * std::max(1.0, fastest));
    if (s > 0.3 && s < 0.7) {
      EXPECT_GT(fastest, 0.05);  // the arm is moving
    }
  }
}

TEST(CheckRetimedPlanTest, ARegionOnTheArmFailsAtOnceAndAFarOnePasses) {
  const RobotCapsuleModel model(kX_WR);
  const Trajectory trajectory = MakeTask(model);
  const PlanPreview plan(trajectory, model);
  HumanOccupancy human;
  const Capsule far{Vector3d(4, 4, 1), Vector3d(4, 4, 1.5), 0.2};
  human.current.assign(kNumHumanParts, far);
  human.predicted.assign(50, std::vector<Capsule>(kNumHumanParts, far));
  PlanCheckOptions options;
  const RegionTimeline clear(human, options);
  const PredictionSpeedScale pass = CalcPredictionSpeedScale(plan, 0.0, clear, options);
  EXPECT_EQ(pass.alpha_pred, 1.0);
  EXPECT_TRUE(pass.full.pass);
  EXPECT_FALSE(std::isfinite(pass.full.t_c));
  EXPECT_EQ(pass.candidates_checked, 1);
  // A hand on the TCP from the start: nothing passes, t_c = 0.
  const Vector3d tcp = model.CalcTcpPosition(trajectory.position());
  for (auto& step : human.predicted) step[7] = Capsule{tcp, tcp, 0.1};
  human.current[7] = Capsule{tcp, tcp, 0.1};
  const RegionTimeline blocked(human, options);
  const PredictionSpeedScale fail = CalcPredictionSpeedScale(plan, 0.0, blocked, options);
  EXPECT_EQ(fail.alpha_pred, 0.0);
  EXPECT_EQ(fail.full.k_fail, 0);
  EXPECT_EQ(fail.full.t_c, 0.0);
  EXPECT_EQ(fail.full.hit.part, 7);
  EXPECT_EQ(fail.candidates_checked, 5);
}

// No speed factor moves the capsule fixed to the base: a region touching the base alone is no
// conflict, while the same region grown to reach the first moving link is one.
TEST(CheckRetimedPlanTest, ARegionOnTheFixedBaseAloneIsNoConflict) {
  const RobotCapsuleModel model(kX_WR);
  const Trajectory trajectory = MakeTask(model);
  const PlanPreview plan(trajectory, model);
  std::vector<Capsule> robot;
  plan.CalcCapsules(0.0, &robot);
  ASSERT_EQ(PandaCapsules()[0].link, 0);
  ASSERT_NE(PandaCapsules()[1].link, 0);
  // A point under the base (a person's knee under the table), nearer the base than any link.
  const Vector3d side = robot[0].p0 + Vector3d(0.0, 0.0, -0.30);
  const double to_base = CalcCapsuleDistance(robot[0], Capsule{side, side, 0.0}).distance;
  double to_moving = std::numeric_limits<double>::infinity();
  for (size_t i = 1; i < robot.size(); ++i) {
    to_moving =
        std::min(to_moving, CalcCapsuleDistance(robot[i], Capsule{side, side, 0.0}).distance);
  }
  ASSERT_LT(to_base + 0.05, to_moving) << "the point must be nearer the base than any link";
  const Capsule far{Vector3d(4, 4, 1), Vector3d(4, 4, 1.5), 0.2};
  auto human_with = [&](double radius) {
    HumanOccupancy human;
    human.current.assign(kNumHumanParts, far);
    human.predicted.assign(50, std::vector<Capsule>(kNumHumanParts, far));
    for (auto& step : human.predicted) step[12] = Capsule{side, side, radius};
    return human;
  };
  PlanCheckOptions options;
  options.check_horizon = PredictiveOptions{}.check_horizon;
  // Overlapping the base by 0.02 m, still clear of every moving link's reach.
  const RegionTimeline on_base(human_with(to_base + 0.02), options);
  const PlanCheckResult base = CheckRetimedPlan(plan, 1.0, 0.0, on_base, options);
  EXPECT_TRUE(base.pass) << "hit robot capsule " << base.hit.robot << " at t_c " << base.t_c;
  const RegionTimeline on_link(human_with(to_moving + 0.02), options);
  const PlanCheckResult link = CheckRetimedPlan(plan, 1.0, 0.0, on_link, options);
  ASSERT_FALSE(link.pass);
  EXPECT_GT(link.hit.robot, 0);
  EXPECT_EQ(link.hit.part, 12);
}

// leave_regions: a region that has reached the TCP fails every plan, unless the plan takes the
// robot out of it (the task moves the TCP along -y) and the option is on; a region on the TCP's
// way fails with the option too, since each stop ahead would end deeper in it.
TEST(CheckRetimedPlanTest, ARobotInARegionMayLeaveItButNotGoDeeper) {
  const RobotCapsuleModel model(kX_WR);
  const Trajectory trajectory = MakeTask(model);
  const PlanPreview plan(trajectory, model);
  const double s = 0.5;  // mid-motion, the TCP moving along -y
  // The trajectory at path time s and full path speed.
  Trajectory moving = trajectory;
  while (moving.path_time() < s) moving.Advance(1.0, 0.01);
  ASSERT_GT(moving.path_speed(), 0.9);
  const Vector3d tcp = model.CalcTcpPosition(moving.position());
  const Vector3d later = model.CalcTcpPosition(moving.CalcPosition(moving.path_time() + 0.1));
  ASSERT_LT(later.y(), tcp.y() - 0.02);
  const PlanPreview from_s(moving, model);
  const Capsule far{Vector3d(4, 4, 1), Vector3d(4, 4, 1.5), 0.2};
  auto human_at = [&](const Vector3d& centre) {
    HumanOccupancy human;
    human.t_observed = moving.elapsed_time();
    human.current.assign(kNumHumanParts, far);
    human.predicted.assign(50, std::vector<Capsule>(kNumHumanParts, far));
    human.current[7] = Capsule{centre, centre, 0.12};
    for (auto& step : human.predicted) step[7] = Capsule{centre, centre, 0.12};
    return human;
  };
  const double t_now = moving.elapsed_time();
  PlanCheckOptions strict, leave;
  strict.check_horizon = leave.check_horizon = PredictiveOptions{}.check_horizon;
  leave.leave_regions = true;
  // Behind the TCP: the plan moves out of it.
  const RegionTimeline behind(human_at(tcp + Vector3d(0.0, 0.08, 0.0)), strict);
  const PlanCheckResult held = CheckRetimedPlan(from_s, 1.0, t_now, behind, strict);
  EXPECT_FALSE(held.pass);
  EXPECT_EQ(held.hit.part, 7);
  const PlanCheckResult left = CheckRetimedPlan(from_s, 1.0, t_now, behind, leave);
  EXPECT_TRUE(left.pass) << "fails at k " << left.k_fail << " on capsule " << left.hit.robot;
  EXPECT_GT(left.samples_leaving, 0);
  EXPECT_LT(left.margin_min, 0.0);  // still inside: the margin says so
  // Ahead of the TCP: every candidate goes deeper.
  const RegionTimeline ahead(human_at(tcp + Vector3d(0.0, -0.08, 0.0)), leave);
  const PlanCheckResult deeper = CheckRetimedPlan(from_s, 1.0, t_now, ahead, leave);
  EXPECT_FALSE(deeper.pass);
  EXPECT_EQ(deeper.hit.part, 7);
  EXPECT_EQ(CalcPredictionSpeedScale(from_s, t_now, ahead, leave).alpha_pred, 0.0);
}

// A region 1 s ahead on the path fails the full-speed plan at about the time the robot gets
// there, while a slow plan (which does not get there within the horizon) passes.
TEST(CheckRetimedPlanTest, ConflictTimeIsWhenThePlanReachesTheRegion) {
  const RobotCapsuleModel model(kX_WR);
  const Trajectory trajectory = MakeTask(model);
  const PlanPreview plan(trajectory, model);
  const Vector3d ahead = model.CalcTcpPosition(trajectory.CalcPosition(0.8));
  HumanOccupancy human;
  const Capsule far{Vector3d(4, 4, 1), Vector3d(4, 4, 1.5), 0.2};
  human.current.assign(kNumHumanParts, far);
  human.predicted.assign(50, std::vector<Capsule>(kNumHumanParts, far));
  for (auto& step : human.predicted) step[7] = Capsule{ahead, ahead, 0.05};
  human.current[7] = Capsule{ahead, ahead, 0.05};
  PlanCheckOptions options;
  const RegionTimeline regions(human, options);
  const PlanCheckResult full = CheckRetimedPlan(plan, 1.0, 0.0, regions, options);
  ASSERT_FALSE(full.pass);
  EXPECT_GT(full.t_c, 0.2);
  EXPECT_LT(full.t_c, 0.8);
  EXPECT_LT(full.margin_min, 0.0);
  const PlanCheckResult slow = CheckRetimedPlan(plan, 0.15, 0.0, regions, options);
  EXPECT_TRUE(slow.pass) << "t_c " << slow.t_c;
}

// safety.md 3.2: rho = kappa max sigma + r_part + Z_d contains the 95 % ellipsoid of the joint's
// Gaussian (kappa = 2.80 = sqrt(chi2_3(0.95))), so at least 95 % of samples lie in the region.
TEST(PredictedRegionsTest, ContainTheGaussians95PercentBall) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> sd(0.005, 0.2);
  std::normal_distribution<double> normal;
  Occupancy occupancy;
  occupancy.dt = 0.04;
  for (int k = 0; k <= 2; ++k) {
    occupancy.mean_p_HJ.push_back(Eigen::Matrix3Xd::Zero(3, kNumJoints));
    Eigen::Matrix3Xd sigma(3, kNumJoints);
    for (int j = 0; j < kNumJoints; ++j) sigma.col(j) = Vector3d(sd(rng), sd(rng), sd(rng));
    occupancy.sigma_p_HJ.push_back(sigma);
    for (int j = 0; j < kNumJoints; ++j) occupancy.mean_p_HJ[k].col(j) = Vector3d(j, 0, 0.1 * k);
  }
  PredictedRegionOptions options;
  const auto regions = CalcPredictedRegions(occupancy, options);
  const auto table = HumanPartTable();
  for (size_t i = 0; i < table.size(); ++i) {
    // Remove the body radius and Z_d (from both ends of a tapered region): what is left must
    // cover the 95 % ball of each end joint's Gaussian.
    Capsule gauss = regions[0][i];
    gauss.radius -= HumanPartRadius(table[i].part, options.body) + options.human_uncertainty;
    for (const bool from : {true, false}) {
      const int j = from ? table[i].joint_from : table[i].joint_to;
      const Vector3d mu = occupancy.mean_p_HJ[1].col(j);
      const Vector3d sigma = occupancy.sigma_p_HJ[1].col(j);
      int inside = 0;
      constexpr int kSamples = 20000;
      for (int n = 0; n < kSamples; ++n) {
        const Vector3d x = mu + Vector3d(sigma.x() * normal(rng), sigma.y() * normal(rng),
                                         sigma.z() * normal(rng));
        if (CalcPointCapsuleDistance(x, gauss) <= 0.0) ++inside;
      }
      EXPECT_GE(inside, 0.95 * kSamples) << HumanPartToString(table[i].part) << " " << from;
      // The 95 % ellipsoid's farthest point (along the largest sigma) is inside too.
      EXPECT_GE(from ? gauss.radius0() : gauss.radius1(), 2.7955 * sigma.maxCoeff() - 1e-12);
    }
  }
  // Calibration c_k scales the Gaussian part at its step only.
  options.calibration.assign(2, 1.0);
  options.calibration[1] = 1.5;
  const auto calibrated = CalcPredictedRegions(occupancy, options);
  EXPECT_EQ(calibrated[0][3].radius, regions[0][3].radius);
  EXPECT_GT(calibrated[1][3].radius, regions[1][3].radius);
  options.calibration = {0.5};
  EXPECT_THROW(CalcPredictedRegions(occupancy, options), std::invalid_argument);
}

}  // namespace
}  // namespace foresight::sim
