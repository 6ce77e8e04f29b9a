// Tests src/sim/ssm.cc: the SSM formulas of safety.md 2 against hand calculations, the scaling
// laws of 4.1 (the linear law is always SSM-safe), rate limiting (4.3) and the pairwise
// assessment over several capsules. The controllers are tested in controller_test.cc.
#include "foresight/sim/ssm.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace foresight::sim {
namespace {

using Eigen::Vector3d;
using ::testing::HasSubstr;

constexpr double kTolerance = 1e-12;  // m or m/s

SsmOptions FixedRule(double v_h = 1.6) {
  SsmOptions options;
  options.human_speed_rule = HumanSpeedRule::kFixed;
  options.human_speed = v_h;
  return options;
}

TEST(SsmOptionsTest, DefaultsAreTheSpecTable) {
  const SsmOptions o;
  EXPECT_EQ(o.human_speed_rule, HumanSpeedRule::kIso13855);
  EXPECT_EQ(o.human_speed, 1.6);
  EXPECT_EQ(o.reaction_time, 0.15);
  EXPECT_EQ(o.braking_deceleration, 2.5);
  EXPECT_EQ(o.max_stop_time, 0.2);
  EXPECT_EQ(o.intrusion_distance, 0.0);
  EXPECT_EQ(o.human_uncertainty, 0.02);
  EXPECT_EQ(o.robot_uncertainty, 0.02);
  EXPECT_EQ(o.contact_speed_max, 0.01);
  EXPECT_EQ(o.scaling_law, ScalingLaw::kLinear);
  EXPECT_EQ(o.alpha_increase_rate, 0.5);
  EXPECT_EQ(o.resume_delay, 0.3);
  EXPECT_EQ(o.resume_margin, 0.05);
  std::string error;
  EXPECT_TRUE(o.IsValid(&error)) << error;
}

TEST(SsmOptionsTest, IsValidNamesTheField) {
  SsmOptions o;
  o.braking_deceleration = 0.0;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_EQ(error, "SsmOptions::braking_deceleration = 0; must be > 0");
  o = SsmOptions{};
  o.resume_alpha = 1.5;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("resume_alpha"));
  o = SsmOptions{};
  o.reaction_time = std::nan("");
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("reaction_time"));
}

TEST(SsmEnumTest, NamesRoundTrip) {
  HumanSpeedRule rule{};
  ASSERT_TRUE(StringToHumanSpeedRule("fixed", &rule));
  EXPECT_EQ(rule, HumanSpeedRule::kFixed);
  EXPECT_STREQ(HumanSpeedRuleToString(HumanSpeedRule::kIso13855), "iso13855");
  ScalingLaw law{};
  ASSERT_TRUE(StringToScalingLaw("exact", &law));
  EXPECT_EQ(law, ScalingLaw::kExact);
  EXPECT_FALSE(StringToScalingLaw("quadratic", &law));
}

// Hand calculations with T_r = 0.15 s, a_s = 2.5 m/s^2, C = 0, Z_d = Z_r = 0.02 m.
TEST(ProtectiveSeparationTest, HandCalculations) {
  const SsmOptions fixed = FixedRule(1.6);
  // S_p(0) = 1.6 * 0.15 + 0.04 = 0.28.
  EXPECT_NEAR(CalcProtectiveSeparation(0.0, fixed), 0.28, kTolerance);
  // S_p(1) = 1 / 5 + 1 * (0.15 + 1.6 / 2.5) + 0.28 = 0.2 + 0.79 + 0.28 = 1.27.
  EXPECT_NEAR(CalcProtectiveSeparation(1.0, fixed), 1.27, kTolerance);
  // The closed form equals the sum of the terms of 2.1 with T_s = v / a_s.
  const double v = 0.7, v_h = 1.6, t_s = v / 2.5;
  const double terms = v_h * (0.15 + t_s) + v * 0.15 + v * v / (2 * 2.5) + 0.0 + 0.02 + 0.02;
  EXPECT_NEAR(CalcProtectiveSeparation(v, fixed), terms, kTolerance);
  SsmOptions intrusion = fixed;
  intrusion.intrusion_distance = 0.85;
  EXPECT_NEAR(CalcProtectiveSeparation(0.0, intrusion), 1.13, kTolerance);
}

TEST(ProtectiveSeparationTest, Iso13855RuleCases) {
  const SsmOptions iso;  // default rule
  // Below 0.5 m with 2.0 m/s: S_p(0) = 0.3 + 0.04 = 0.34; S_p(0.1) = 0.002 + 0.095 + 0.34.
  EXPECT_NEAR(CalcProtectiveSeparation(0.0, iso), 0.34, kTolerance);
  EXPECT_NEAR(CalcProtectiveSeparation(0.1, iso), 0.437, kTolerance);
  // 0.2 m/s: with 2.0 m/s 0.538 > 0.5, with 1.6 m/s 0.446, floored at 0.5.
  EXPECT_NEAR(CalcProtectiveSeparation(0.2, iso), 0.5, kTolerance);
  // 1 m/s: with 2.0 m/s 1.49 > 0.5, so 1.6 m/s: 1.27.
  EXPECT_NEAR(CalcProtectiveSeparation(1.0, iso), 1.27, kTolerance);
  // Continuous and non-decreasing in v.
  double previous = CalcProtectiveSeparation(0.0, iso);
  for (int i = 1; i <= 4000; ++i) {
    const double s_p = CalcProtectiveSeparation(i * 0.0005, iso);
    EXPECT_GE(s_p, previous - kTolerance);
    EXPECT_LE(s_p - previous, 0.002);  // no jumps on a 0.5 mm/s grid
    previous = s_p;
  }
}

TEST(AllowedSpeedTest, HandCalculations) {
  const SsmOptions fixed = FixedRule(1.6);
  EXPECT_NEAR(CalcAllowedSpeed(1.27, fixed), 1.0, kTolerance);
  // D = 0.775 - 0.28 = 0.495, B = 0.79: v = 2.5 (sqrt(0.6241 + 0.396) - 0.79) = 0.55.
  EXPECT_NEAR(CalcAllowedSpeed(0.775, fixed), 0.55, kTolerance);
  EXPECT_EQ(CalcAllowedSpeed(0.28, fixed), 0.0);
  EXPECT_EQ(CalcAllowedSpeed(0.1, fixed), 0.0);
  EXPECT_EQ(CalcAllowedSpeed(-0.3, fixed), 0.0);
  const SsmOptions iso;
  EXPECT_NEAR(CalcAllowedSpeed(0.437, iso), 0.1, kTolerance);
  EXPECT_NEAR(CalcAllowedSpeed(1.27, iso), 1.0, kTolerance);
  EXPECT_EQ(CalcAllowedSpeed(0.34, iso), 0.0);
  // At exactly 0.5 m the whole floor plateau is admissible: up to S_p(v; 1.6) = 0.5.
  const double v_plateau = CalcAllowedSpeed(0.5, 1.6, iso);
  EXPECT_NEAR(CalcAllowedSpeed(0.5, iso), v_plateau, kTolerance);
  EXPECT_NEAR(CalcProtectiveSeparation(v_plateau, 1.6, iso), 0.5, kTolerance);
}

TEST(AllowedSpeedTest, InvertsProtectiveSeparation) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> dist(0.0, 3.0);
  for (const auto rule : {HumanSpeedRule::kFixed, HumanSpeedRule::kIso13855}) {
    SsmOptions options;
    options.human_speed_rule = rule;
    const double s_p0 = CalcProtectiveSeparation(0.0, options);
    for (int i = 0; i < 1000; ++i) {
      const double d = dist(rng);
      const double v = CalcAllowedSpeed(d, options);
      if (d <= s_p0) {
        EXPECT_EQ(v, 0.0);
      } else {
        // S_p(v_allow(d)) == d, and a little faster violates.
        EXPECT_NEAR(CalcProtectiveSeparation(v, options), d, 1e-12) << "d = " << d;
        EXPECT_GT(CalcProtectiveSeparation(v + 1e-6, options), d);
      }
    }
  }
}

TEST(DirectedSpeedTest, ProjectsAndFloorsAtZero) {
  const Vector3d n(1, 0, 0);
  EXPECT_NEAR(CalcDirectedSpeed(Vector3d(0.3, 0.4, 0), n), 0.3, kTolerance);
  EXPECT_EQ(CalcDirectedSpeed(Vector3d(-0.3, 0.4, 0), n), 0.0);
}

TEST(ViolationTest, StrictlyBelowProtectiveSeparation) {
  const SsmOptions fixed = FixedRule(1.6);
  EXPECT_TRUE(IsSsmViolation(1.26, 1.0, fixed));
  EXPECT_FALSE(IsSsmViolation(1.28, 1.0, fixed));
  EXPECT_TRUE(IsSsmViolation(0.2, 0.0, fixed));  // S_p(0) = 0.28 still applies at rest
}

TEST(CurrentSpeedScaleTest, HandCalculations) {
  SsmOptions fixed = FixedRule(1.6);
  // d_stop = 0.28, d_full = S_p(1) = 1.27: d = 0.775 is half way.
  EXPECT_NEAR(CalcCurrentSpeedScale(0.775, 1.0, fixed), 0.5, kTolerance);
  EXPECT_EQ(CalcCurrentSpeedScale(2.0, 1.0, fixed), 1.0);
  EXPECT_EQ(CalcCurrentSpeedScale(0.2, 1.0, fixed), 0.0);
  EXPECT_EQ(CalcCurrentSpeedScale(0.2, 0.0, fixed), 1.0);  // resting or moving away
  fixed.scaling_law = ScalingLaw::kExact;
  EXPECT_NEAR(CalcCurrentSpeedScale(0.775, 1.0, fixed), 0.55, 1e-9);
  EXPECT_NEAR(CalcCurrentSpeedScale(0.775, 0.5, fixed), 1.0, kTolerance);
}

TEST(CurrentSpeedScaleTest, LinearLawIsAlwaysSsmSafe) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> dist(0.0, 2.5);
  std::uniform_real_distribution<double> speed(0.0, 2.0);
  for (const auto rule : {HumanSpeedRule::kFixed, HumanSpeedRule::kIso13855}) {
    for (const auto law : {ScalingLaw::kLinear, ScalingLaw::kExact}) {
      SsmOptions options;
      options.human_speed_rule = rule;
      options.scaling_law = law;
      const double d_stop = CalcProtectiveSeparation(0.0, options);
      for (int i = 0; i < 2000; ++i) {
        const double d = dist(rng);
        const double v_nom = speed(rng);
        const double alpha = CalcCurrentSpeedScale(d, v_nom, options);
        ASSERT_GE(alpha, 0.0);
        ASSERT_LE(alpha, 1.0);
        if (alpha > 0.0) {
          EXPECT_LE(CalcProtectiveSeparation(alpha * v_nom, options), d + 1e-12)
              << HumanSpeedRuleToString(rule) << " " << ScalingLawToString(law) << " d = " << d
              << " v_nom = " << v_nom;
        } else {
          EXPECT_LT(d, CalcProtectiveSeparation(0.0, options) + 1e-9);
        }
        if (d > d_stop + 1e-9 && v_nom > 0.0) {
          EXPECT_GT(alpha, 0.0);
        }
        if (rule == HumanSpeedRule::kFixed && law == ScalingLaw::kLinear) {
          // The chord lies above the convex S_p: linear is never faster than exact.
          SsmOptions exact = options;
          exact.scaling_law = ScalingLaw::kExact;
          EXPECT_LE(alpha, CalcCurrentSpeedScale(d, v_nom, exact) + 1e-12);
        }
      }
    }
  }
}

TEST(CurrentSpeedScaleTest, Iso13855LinearChordIsBisectedDown) {
  // With v_nom = 1 m/s: d_stop = 0.34, d_full = 1.27. At d = 0.5 the chord gives
  // alpha = 0.16/0.93 = 0.172, speed 0.172 m/s with S_p(0.172) = 0.5 (plateau): safe, kept.
  // At d = 0.45 the chord gives 0.118 with S_p = 0.4592 > 0.45: must be cut.
  const SsmOptions iso;
  const double chord = (0.45 - 0.34) / (1.27 - 0.34);
  EXPECT_GT(CalcProtectiveSeparation(chord, iso), 0.45);
  const double alpha = CalcCurrentSpeedScale(0.45, 1.0, iso);
  EXPECT_LT(alpha, chord);
  EXPECT_LE(CalcProtectiveSeparation(alpha, iso), 0.45 + 1e-12);
  EXPECT_NEAR(alpha, CalcAllowedSpeed(0.45, iso), 1e-9);  // bisected to the largest safe
}

TEST(RateLimitTest, LimitsBothDirections) {
  EXPECT_NEAR(RateLimitSpeedScale(0.2, 1.0, 0.1, 0.5, 10.0), 0.25, kTolerance);
  EXPECT_NEAR(RateLimitSpeedScale(0.9, 1.0, 0.4, 0.5, 10.0), 1.0, kTolerance);
  EXPECT_NEAR(RateLimitSpeedScale(1.0, 0.0, 0.01, 0.5, 10.0), 0.9, kTolerance);
  EXPECT_EQ(RateLimitSpeedScale(1.0, 0.0, 0.01, 0.5, std::numeric_limits<double>::infinity()), 0.0);
  EXPECT_EQ(RateLimitSpeedScale(0.3, 0.0, 0.0, 0.5, std::numeric_limits<double>::infinity()), 0.3);
}

// One robot capsule along z at x = 0 moving +x at speed v, one human sphere on the x axis.
struct OneArm {
  std::vector<Capsule> robot{{Vector3d(0, 0, 0), Vector3d(0, 0, 1), 0.05}};
  std::vector<CapsuleVelocity> velocity{{Vector3d(0, 0, 0), Vector3d(0, 0, 0)}};
  std::vector<CapsuleVelocity> nominal{{Vector3d(1, 0, 0), Vector3d(1, 0, 0)}};
  std::vector<Capsule> human{{Vector3d(1, 0, 0.5), Vector3d(1, 0, 0.5), 0.1}};
};

TEST(AssessSsmTest, DirectedSpeedOfClosestPairAndAlpha) {
  OneArm arm;
  const SsmOptions fixed = FixedRule(1.6);
  // The closest robot point is (0, 0, 0.5), moving (0.6, 0.8, 0) m/s: v_dir = 0.6.
  arm.velocity[0] = {Vector3d(0.6, 0.8, 0), Vector3d(0.6, 0.8, 0)};
  const SsmAssessment a = AssessSsm(arm.robot, arm.velocity, arm.nominal, arm.human, fixed);
  EXPECT_NEAR(a.min_separation, 0.85, kTolerance);
  EXPECT_EQ(a.robot_index, 0);
  EXPECT_EQ(a.human_index, 0);
  EXPECT_NEAR(a.directed_speed, 0.6, kTolerance);
  const double s_p = CalcProtectiveSeparation(0.6, fixed);
  EXPECT_NEAR(a.protective_separation, s_p, kTolerance);
  EXPECT_EQ(a.violation, 0.85 < s_p);
  EXPECT_NEAR(a.max_violation_depth, s_p - 0.85, kTolerance);
  EXPECT_NEAR(a.max_robot_speed, 1.0, kTolerance);
  EXPECT_NEAR(a.alpha_now, CalcCurrentSpeedScale(0.85, 1.0, fixed), kTolerance);
  EXPECT_NEAR(a.resume_clearance, 0.85 - CalcProtectiveSeparation(0.3, fixed), kTolerance);
  ASSERT_EQ(a.min_separation_by_human.size(), 1u);
}

TEST(AssessSsmTest, InterpolatesEndPointVelocities) {
  OneArm arm;
  // Rotating about the base: the top moves at 1 m/s, the middle at 0.5 m/s toward the human.
  arm.velocity[0] = {Vector3d::Zero(), Vector3d(1, 0, 0)};
  const SsmAssessment a = AssessSsm(arm.robot, arm.velocity, arm.nominal, arm.human, SsmOptions{});
  EXPECT_NEAR(a.directed_speed, 0.5, kTolerance);
}

// Axes that touch (the human point on the robot's axis) leave no direction from the robot to the
// person: the pair takes the robot's full speed, not its component along some direction.
TEST(AssessSsmTest, TouchingAxesTakeTheFullSpeed) {
  OneArm arm;
  const SsmOptions fixed = FixedRule(1.6);
  arm.velocity[0] = {Vector3d(0.3, -0.4, 0), Vector3d(0.3, -0.4, 0)};  // 0.5 m/s
  arm.nominal[0] = {Vector3d(0, 0.6, 0.8), Vector3d(0, 0.6, 0.8)};     // 1 m/s
  arm.human[0].p0 = arm.human[0].p1 = Vector3d(0, 0, 0.5);
  const double lookahead = 0.01;
  const SsmAssessment a =
      AssessSsm(arm.robot, arm.velocity, arm.nominal, arm.human, fixed, lookahead);
  EXPECT_NEAR(a.min_separation, -0.15, kTolerance);  // the radii overlap entirely
  EXPECT_EQ(a.p_W_robot, a.p_W_human);
  EXPECT_NEAR(a.directed_speed, 0.5, kTolerance);
  const double s_p = CalcProtectiveSeparation(0.5, fixed);
  EXPECT_NEAR(a.protective_separation, s_p, kTolerance);
  EXPECT_TRUE(a.violation);
  EXPECT_NEAR(a.max_violation_depth, s_p + 0.15, kTolerance);
  EXPECT_NEAR(a.alpha_now, CalcCurrentSpeedScale(-0.15 - (1.6 + 1.0) * lookahead, 1.0, fixed),
              kTolerance);
  EXPECT_NEAR(a.resume_clearance, -0.15 - CalcProtectiveSeparation(0.3 * 1.0, fixed), kTolerance);
  // The control: the same person 1 mm off the axis, behind the robot's motion, gets v_dir = 0.
  arm.human[0].p0 = arm.human[0].p1 = Vector3d(-0.0006, 0.0008, 0.5);
  const SsmAssessment b =
      AssessSsm(arm.robot, arm.velocity, arm.nominal, arm.human, fixed, lookahead);
  EXPECT_NEAR(b.directed_speed, 0.0, kTolerance);
  EXPECT_NEAR(b.protective_separation, CalcProtectiveSeparation(0.0, fixed), kTolerance);
}

// Without robot or without human capsules there is no pair: nothing is near, nothing violated,
// full speed; the robot's speed is still reported.
TEST(AssessSsmTest, EmptyCapsuleSetsHaveNoPair) {
  OneArm arm;
  arm.velocity[0] = {Vector3d(0, 0, 0), Vector3d(0.6, 0.8, 0)};
  const SsmOptions options;
  auto expect_no_pair = [](const SsmAssessment& a) {
    EXPECT_EQ(a.min_separation, std::numeric_limits<double>::infinity());
    EXPECT_EQ(a.robot_index, -1);
    EXPECT_EQ(a.human_index, -1);
    EXPECT_FALSE(a.violation);
    EXPECT_EQ(a.max_violation_depth, -std::numeric_limits<double>::infinity());
    EXPECT_EQ(a.alpha_now, 1.0);
    EXPECT_EQ(a.resume_clearance, std::numeric_limits<double>::infinity());
    EXPECT_EQ(a.directed_speed, 0.0);
  };
  {
    SCOPED_TRACE("no human");
    const SsmAssessment a = AssessSsm(arm.robot, arm.velocity, arm.nominal, {}, options, 0.01);
    expect_no_pair(a);
    EXPECT_NEAR(a.max_robot_speed, 1.0, kTolerance);
    EXPECT_TRUE(a.min_separation_by_human.empty());
  }
  {
    SCOPED_TRACE("no robot");
    const SsmAssessment a = AssessSsm({}, {}, {}, arm.human, options, 0.01);
    expect_no_pair(a);
    EXPECT_EQ(a.max_robot_speed, 0.0);
    ASSERT_EQ(a.min_separation_by_human.size(), 1u);
    EXPECT_EQ(a.min_separation_by_human[0], std::numeric_limits<double>::infinity());
  }
  {
    SCOPED_TRACE("neither");
    expect_no_pair(AssessSsm({}, {}, {}, {}, options));
  }
}

TEST(AssessSsmTest, RejectsSizeMismatch) {
  OneArm arm;
  arm.velocity.clear();
  EXPECT_THROW(AssessSsm(arm.robot, arm.velocity, arm.nominal, arm.human, SsmOptions{}),
               std::invalid_argument);
}

// Several robot and human capsules: every output of AssessSsm is the extreme over all pairs,
// computed here pair by pair (taking the closest pair's alpha instead of the minimum over
// pairs would fail: the closest pair is often a slow one).
TEST(AssessSsmTest, EveryQuantityIsTheExtremeOverAllPairs) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> pos(-1.0, 1.0), vel(-1.5, 1.5), rad(0.02, 0.15);
  auto point = [&] { return Vector3d(pos(rng), pos(rng), pos(rng)); };
  auto velocity = [&] { return Vector3d(vel(rng), vel(rng), vel(rng)); };
  int closest_pair_was_not_binding = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<Capsule> robot, human;
    std::vector<CapsuleVelocity> v, v_nom;
    for (int i = 0; i < 4; ++i) {
      robot.push_back({point(), point(), rad(rng)});
      const CapsuleVelocity nominal{velocity(), velocity()};
      v_nom.push_back(nominal);
      v.push_back({0.7 * nominal.v0, 0.7 * nominal.v1});
    }
    for (int j = 0; j < 5; ++j) human.push_back({3.0 * point(), 3.0 * point(), rad(rng)});
    const SsmOptions options;
    const double lookahead = 0.01;
    const SsmAssessment all = AssessSsm(robot, v, v_nom, human, options, lookahead);
    double alpha = 1.0, depth = -1e300, clearance = 1e300, d_min = 1e300, speed = 0.0;
    bool violation = false;
    double alpha_closest = 1.0;
    SsmAssessment closest;
    int closest_robot = -1, closest_human = -1;
    std::vector<double> by_human(human.size(), 1e300);
    for (size_t i = 0; i < robot.size(); ++i) {
      speed = std::max({speed, v[i].v0.norm(), v[i].v1.norm()});
      for (size_t j = 0; j < human.size(); ++j) {
        const SsmAssessment one =
            AssessSsm(std::span(&robot[i], 1), std::span(&v[i], 1), std::span(&v_nom[i], 1),
                      std::span(&human[j], 1), options, lookahead);
        alpha = std::min(alpha, one.alpha_now);
        depth = std::max(depth, one.max_violation_depth);
        clearance = std::min(clearance, one.resume_clearance);
        violation = violation || one.violation;
        by_human[j] = std::min(by_human[j], one.min_separation);
        if (one.min_separation < d_min) {
          d_min = one.min_separation;
          alpha_closest = one.alpha_now;
          closest = one;
          closest_robot = static_cast<int>(i);
          closest_human = static_cast<int>(j);
        }
      }
    }
    EXPECT_NEAR(all.alpha_now, alpha, kTolerance);
    EXPECT_NEAR(all.max_violation_depth, depth, kTolerance);
    EXPECT_NEAR(all.resume_clearance, clearance, kTolerance);
    EXPECT_NEAR(all.min_separation, d_min, kTolerance);
    EXPECT_EQ(all.violation, violation);
    EXPECT_NEAR(all.max_robot_speed, speed, kTolerance);
    // The closest pair's own numbers.
    EXPECT_EQ(all.robot_index, closest_robot);
    EXPECT_EQ(all.human_index, closest_human);
    EXPECT_NEAR(all.directed_speed, closest.directed_speed, kTolerance);
    EXPECT_NEAR(all.protective_separation, closest.protective_separation, kTolerance);
    EXPECT_TRUE((all.p_W_robot - closest.p_W_robot).isZero(kTolerance));
    EXPECT_TRUE((all.p_W_human - closest.p_W_human).isZero(kTolerance));
    ASSERT_EQ(all.min_separation_by_human.size(), human.size());
    for (size_t j = 0; j < human.size(); ++j) {
      EXPECT_NEAR(all.min_separation_by_human[j], by_human[j], kTolerance) << j;
    }
    if (alpha_closest > alpha + 1e-6) ++closest_pair_was_not_binding;
  }
  // The cases must include ones where the closest pair does not decide alpha.
  EXPECT_GT(closest_pair_was_not_binding, 10);
}

}  // namespace
}  // namespace foresight::sim
