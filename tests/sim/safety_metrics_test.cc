// Tests src/sim/safety_metrics.cc: hindsight safety (safety.md 7.2) on a scripted approach,
// contact energy against the 7.1 table, capsule-box distance against brute force, static and
// self collisions with our Panda FK, and the SafetyMetrics accumulator (episodes, the violation
// split, d_p05, the run loop's original definitions, ToJson).
#include "foresight/sim/safety_metrics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/test_util.h"
#include "foresight/sim/panda.h"
#include "foresight/sim/scene.h"

namespace foresight::sim {
namespace {

using Eigen::Vector3d;
using ::foresight::testing::CompareMatrices;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTolerance = 1e-12;  // m, s

Capsule Sphere(const Vector3d& p, double r) { return {p, p, r}; }

// Robot capsules of our FK in R (= W for a base at the origin), in PandaCapsules() order.
std::vector<Capsule> PandaCapsulesAt(const PandaVector& q) {
  const auto X_RL = CalcPandaLinkPoses(q);
  std::vector<Capsule> out;
  for (const RobotCapsule& c : PandaCapsules()) {
    out.push_back({X_RL[c.link] * c.p0_L, X_RL[c.link] * c.p1_L, c.radius});
  }
  return out;
}

std::vector<std::string> PandaCapsuleNames() {
  std::vector<std::string> names;
  for (const RobotCapsule& c : PandaCapsules()) names.push_back(c.name);
  return names;
}

// ---- Hindsight safety ------------------------------------------------------------------------

TEST(HindsightTest, WindowAndStopDistanceAreTheSpecFormulas) {
  const SsmOptions o;  // T_r 0.15 s, a_s 2.5 m/s^2, Z_r 0.02 m
  EXPECT_NEAR(CalcHindsightWindow(0.5, o), 0.15 + 0.2, kTolerance);
  EXPECT_NEAR(CalcHindsightStopDistance(0.5, o), 0.075 + 0.05 + 0.02, kTolerance);
  EXPECT_NEAR(CalcHindsightStopDistance(0.0, o), 0.02, kTolerance);
}

// The scripted approach: a robot sphere (r 0.05) at the origin; a human sphere (r 0.1) on the
// x axis at x(tau) = 1 - tau for tau <= 0.75 s (1 m/s toward the robot), then standing at
// x = 0.25. The robot moves at v = 0.5 m/s, so the window is 0.35 s and the stop distance
// 0.145 m. By hand:
//   margin(t) = x(t + 0.35) - 0.15 - 0.145 = 0.355 - t for t <= 0.4, -0.045 after.
double HumanX(double tau) { return tau <= 0.75 ? 1.0 - tau : 0.25; }
constexpr double kRobotSpeed = 0.5;
constexpr double kHumanRadius = 0.1;
Capsule RobotSphere() { return Sphere(Vector3d::Zero(), 0.05); }

double HandMargin(double t) { return 0.705 - std::min(t + 0.35, 0.75); }

// The true human capsules at 8 times over [t, t + window], both ends included.
std::vector<std::vector<Capsule>> TrueWindow(double t, double window) {
  std::vector<std::vector<Capsule>> out;
  for (int j = 0; j <= 7; ++j) {
    const double tau = t + window * j / 7.0;
    out.push_back({Sphere(Vector3d(HumanX(tau), 0, 0), kHumanRadius)});
  }
  return out;
}

TEST(HindsightTest, ScriptedApproachMatchesHandCalculation) {
  const SsmOptions o;
  const double window = CalcHindsightWindow(kRobotSpeed, o);
  ASSERT_NEAR(window, 0.35, kTolerance);
  const std::vector<Capsule> robot = {RobotSphere()};
  for (const double t : {0.0, 0.2, 0.36, 0.4, 0.6}) {
    const auto true_window = TrueWindow(t, window);
    EXPECT_NEAR(CalcHindsightMargin(robot, kRobotSpeed, true_window, o), HandMargin(t), 1e-12)
        << "t = " << t;
  }
  EXPECT_NEAR(HandMargin(0.0), 0.355, kTolerance);
  EXPECT_NEAR(HandMargin(0.6), -0.045, kTolerance);
}

TEST(HindsightTest, UnsafeStepsAndEpisodes) {
  // 30 steps of 0.04 s: moving for k = 0..19, stopped for 20..24, moving again for 25..29.
  // Unsafe where the margin < 0: k = 9..19 (t = 0.36 .. 0.76; k = 8 has +0.035 m) and 25..29,
  // i.e. 16 steps in two episodes.
  const SsmOptions o;
  const double dt = 0.04;
  const std::vector<Capsule> robot = {RobotSphere()};
  SafetyMetrics metrics(o);
  int unsafe_steps = 0;
  for (int k = 0; k < 30; ++k) {
    SafetyStep step;
    step.t = k * dt;
    step.dt = dt;
    step.robot_moving = k < 20 || k >= 25;
    if (step.robot_moving) {
      const auto true_window = TrueWindow(step.t, CalcHindsightWindow(kRobotSpeed, o));
      step.hindsight_margin = CalcHindsightMargin(robot, kRobotSpeed, true_window, o);
      if (step.hindsight_margin < 0) ++unsafe_steps;
    }
    metrics.Add(step);
  }
  ASSERT_EQ(unsafe_steps, 16);
  const SafetySummary s = metrics.Summary({}, {}, 30 * dt);
  EXPECT_NEAR(s.t_unsafe, 16 * dt, 1e-12);
  EXPECT_EQ(s.n_unsafe, 2);
  EXPECT_NEAR(s.hindsight_margin_min, -0.045, 1e-12);
}

TEST(HindsightTest, MarginsOfStepsThatDoNotMoveAreIgnored) {
  SafetyMetrics metrics(SsmOptions{});
  SafetyStep step;
  step.dt = 0.1;
  step.robot_moving = false;
  step.hindsight_margin = -1.0;  // a caller's mistake: not moving, yet a margin
  metrics.Add(step);
  step.robot_moving = true;
  step.hindsight_margin = std::numeric_limits<double>::quiet_NaN();  // no true future
  metrics.Add(step);
  step.hindsight_margin = -0.5;
  metrics.Add(step);
  step.hindsight_margin = 0.2;
  metrics.Add(step);
  step.hindsight_margin = -0.1;
  metrics.Add(step);
  const SafetySummary s = metrics.Summary({}, {}, 0.5);
  EXPECT_NEAR(s.t_unsafe, 0.2, kTolerance);
  EXPECT_EQ(s.n_unsafe, 2);
  EXPECT_EQ(s.hindsight_margin_min, -0.5);
}

TEST(HindsightTest, MinimumOverEveryPairAndTime) {
  // Robot: three spheres on the y axis. Human: two times of three parts. The closest pair is
  // robot 2 (y = 2, r 0.1) and part 1 of the second time (y = 2.5, r 0.2): d = 0.2; every other
  // pair is farther (the first robot x first human pair is 1.4 m apart).
  const SsmOptions o;
  const std::vector<Capsule> robot = {Sphere(Vector3d(0, 0, 0), 0.1),
                                      Sphere(Vector3d(0, 1, 0), 0.1),
                                      Sphere(Vector3d(0, 2, 0), 0.1)};
  const std::vector<std::vector<Capsule>> window = {
      {Sphere(Vector3d(1.5, 0, 0), 0.0), Sphere(Vector3d(0, 3, 0), 0.2),
       Sphere(Vector3d(0, 0, 5), 0.1)},
      {Sphere(Vector3d(1.5, 0, 0), 0.0), Sphere(Vector3d(0, 2.5, 0), 0.2),
       Sphere(Vector3d(0, 0, 5), 0.1)},
  };
  const double v = 0.3;
  EXPECT_NEAR(CalcHindsightMargin(robot, v, window, o), 0.2 - CalcHindsightStopDistance(v, o),
              1e-12);
  // A fourth, capsule-shaped robot part: the segment from (0.3, 2, 0) to (0.3, 2.5, 0) (r 0.05)
  // passes 0.3 from part 1's centre at the second time, d = 0.3 - 0.25, the new minimum.
  std::vector<Capsule> robot2 = robot;
  robot2.push_back({Vector3d(0.3, 2.0, 0), Vector3d(0.3, 2.5, 0), 0.05});
  EXPECT_NEAR(CalcHindsightMargin(robot2, v, window, o), 0.05 - CalcHindsightStopDistance(v, o),
              1e-12);
}

TEST(HindsightTest, EmptySetsAreInfiniteAndBadSpeedThrows) {
  const SsmOptions o;
  const std::vector<Capsule> robot = {RobotSphere()};
  const std::vector<std::vector<Capsule>> empty_window;
  const std::vector<std::vector<Capsule>> window = {{Sphere(Vector3d(1, 0, 0), 0.1)}};
  EXPECT_EQ(CalcHindsightMargin(robot, 0.1, empty_window, o), kInf);
  EXPECT_EQ(CalcHindsightMargin({}, 0.1, window, o), kInf);
  const std::vector<std::vector<Capsule>> empty_entries = {{}, {}};
  EXPECT_EQ(CalcHindsightMargin(robot, 0.1, empty_entries, o), kInf);
  EXPECT_THROW(CalcHindsightMargin(robot, -0.1, window, o), std::invalid_argument);
  EXPECT_THROW(CalcHindsightMargin(robot, std::nan(""), window, o), std::invalid_argument);
}

// ---- Contact energy --------------------------------------------------------------------------

struct TableRow {
  BodyRegion region;
  double e_max, e_max_tolerance;  // [J], half a unit of the table's last digit
  double v_max, v_max_tolerance;  // [m/s]
};

// safety.md 7.1 for m_R = 8.8 kg.
constexpr std::array<TableRow, kNumBodyRegions> kTable = {{
    {BodyRegion::kSkullForehead, 0.23, 0.005, 0.39, 0.005},
    {BodyRegion::kFace, 0.11, 0.005, 0.28, 0.005},
    {BodyRegion::kNeck, 0.90, 0.005, 1.31, 0.005},
    {BodyRegion::kBackShoulders, 2.5, 0.05, 0.84, 0.005},
    {BodyRegion::kChest, 1.6, 0.05, 0.66, 0.005},
    {BodyRegion::kAbdomen, 2.4, 0.05, 0.82, 0.005},
    {BodyRegion::kPelvis, 2.6, 0.05, 0.85, 0.005},
    {BodyRegion::kUpperArmElbow, 1.5, 0.05, 1.16, 0.005},
    {BodyRegion::kLowerArmWrist, 1.3, 0.05, 1.25, 0.005},
    {BodyRegion::kHandFingers, 0.52, 0.005, 1.36, 0.005},
    {BodyRegion::kThighKnee, 1.9, 0.05, 0.70, 0.005},
    {BodyRegion::kLowerLeg, 0.56, 0.005, 0.38, 0.005},
}};

TEST(ContactEnergyTest, TableOfSafetyMd71) {
  ASSERT_EQ(static_cast<int>(kTable.size()), kNumBodyRegions);
  std::set<std::string> names;
  for (const TableRow& row : kTable) {
    SCOPED_TRACE(BodyRegionToString(row.region));
    names.insert(BodyRegionToString(row.region));
    EXPECT_NEAR(CalcMaxContactEnergy(row.region), row.e_max, row.e_max_tolerance);
    EXPECT_NEAR(CalcMaxRelativeSpeed(row.region, 8.8), row.v_max, row.v_max_tolerance);
  }
  EXPECT_EQ(static_cast<int>(names.size()), kNumBodyRegions);
  EXPECT_TRUE(GetBodyRegionLimits(BodyRegion::kFace).never_acceptable);
  EXPECT_TRUE(GetBodyRegionLimits(BodyRegion::kSkullForehead).never_acceptable);
  EXPECT_FALSE(GetBodyRegionLimits(BodyRegion::kChest).never_acceptable);
  EXPECT_THROW(GetBodyRegionLimits(static_cast<BodyRegion>(kNumBodyRegions)),
               std::invalid_argument);
}

TEST(ContactEnergyTest, PartsMapToTheSpecRegions) {
  EXPECT_EQ(BodyRegionOfPart(HumanPart::kHead), BodyRegion::kFace);
  EXPECT_EQ(BodyRegionOfPart(HumanPart::kTorso), BodyRegion::kChest);
  for (const HumanPart p : {HumanPart::kLeftUpperArm, HumanPart::kRightUpperArm}) {
    EXPECT_EQ(BodyRegionOfPart(p), BodyRegion::kUpperArmElbow);
  }
  for (const HumanPart p : {HumanPart::kLeftForearm, HumanPart::kRightForearm}) {
    EXPECT_EQ(BodyRegionOfPart(p), BodyRegion::kLowerArmWrist);
  }
  for (const HumanPart p : {HumanPart::kLeftHand, HumanPart::kRightHand}) {
    EXPECT_EQ(BodyRegionOfPart(p), BodyRegion::kHandFingers);
  }
  for (const HumanPart p : {HumanPart::kLeftThigh, HumanPart::kRightThigh}) {
    EXPECT_EQ(BodyRegionOfPart(p), BodyRegion::kThighKnee);
  }
  for (const HumanPart p : {HumanPart::kLeftShank, HumanPart::kRightShank, HumanPart::kLeftFoot,
                            HumanPart::kRightFoot}) {
    EXPECT_EQ(BodyRegionOfPart(p), BodyRegion::kLowerLeg);
  }
}

TEST(ContactEnergyTest, RatioIsOneAtTheTableSpeed) {
  // The table's v_rel,max is rounded to 0.005 m/s, so the ratio (v / v_max)^2 is 1 within
  // 2 * 0.005 / v_max.
  for (int i = 1; i < kNumHumanParts; ++i) {  // every part but the head
    const auto part = static_cast<HumanPart>(i);
    SCOPED_TRACE(HumanPartToString(part));
    const BodyRegion region = BodyRegionOfPart(part);
    const TableRow& row = kTable[static_cast<size_t>(region)];
    ASSERT_EQ(row.region, region);
    EXPECT_NEAR(CalcContactEnergyRatio(part, row.v_max, 8.8), 1.0, 2 * 0.005 / row.v_max);
  }
  // Chest, spelled out: 0.66 m/s gives 1 within rounding.
  EXPECT_NEAR(CalcContactEnergyRatio(HumanPart::kTorso, 0.66, 8.8), 1.0, 0.016);
  // E = 1/2 mu v^2 over E_max: quadratic in v, and the sign of v_rel does not matter.
  const double r1 = CalcContactEnergyRatio(HumanPart::kLeftHand, 0.3, 8.8);
  EXPECT_NEAR(CalcContactEnergyRatio(HumanPart::kLeftHand, 0.6, 8.8), 4 * r1, 1e-12);
  EXPECT_NEAR(CalcContactEnergyRatio(HumanPart::kLeftHand, -0.3, 8.8), r1, 1e-15);
  const double mu = CalcReducedMass(0.6, 8.8);
  EXPECT_NEAR(r1, 0.5 * mu * 0.09 / (280.0 * 280.0 / (2 * 75000.0)), 1e-12);
  EXPECT_EQ(CalcContactEnergyRatio(HumanPart::kTorso, 0.0, 8.8), 0.0);
}

TEST(ContactEnergyTest, HeadContactIsNeverAcceptable) {
  EXPECT_EQ(CalcContactEnergyRatio(HumanPart::kHead, 1e-6, 8.8), kInf);
  EXPECT_EQ(CalcContactEnergyRatio(HumanPart::kHead, 0.5, 8.8), kInf);
  EXPECT_EQ(CalcContactEnergyRatio(HumanPart::kHead, 0.0, 8.8), 0.0);
}

TEST(ContactEnergyTest, BadInputThrows) {
  EXPECT_THROW(CalcContactEnergyRatio(HumanPart::kTorso, 0.1, 0.0), std::invalid_argument);
  EXPECT_THROW(CalcContactEnergyRatio(HumanPart::kTorso, kInf, 8.8), std::invalid_argument);
  EXPECT_THROW(SafetyMetrics(SsmOptions{}, -1.0), std::invalid_argument);
}

TEST(ContactEnergyTest, PandaEffectiveMass) {
  // (4.97 + 0.65 + 3.23 + 3.59 + 1.23 + 1.67 + 0.74) / 2 + 0.73 = 8.77 kg.
  EXPECT_NEAR(PandaEffectiveMass(), 8.77, 1e-12);
  EXPECT_NEAR(PandaEffectiveMass(), 8.8, 0.05);
}

// ---- Capsule-box distance --------------------------------------------------------------------

double BruteForceSegmentBoxDistance(const Vector3d& p0, const Vector3d& p1,
                                    const AxisAlignedBox& box, int samples) {
  double best = kInf;
  for (int i = 0; i <= samples; ++i) {
    const Vector3d p = p0 + (p1 - p0) * (static_cast<double>(i) / samples);
    best = std::min(best, (p - p.cwiseMax(box.min_W).cwiseMin(box.max_W)).norm());
  }
  return best;
}

TEST(CapsuleBoxTest, AnalyticCases) {
  const AxisAlignedBox box{Vector3d(0, 0, 0), Vector3d(1, 2, 3)};
  // Parallel to a face above it.
  auto c = CalcSegmentBoxClosestPoints(Vector3d(-1, 1, 4), Vector3d(2, 1, 4), box);
  EXPECT_NEAR(c.distance, 1.0, kTolerance);
  // Beside a face, ending at the height of an edge: closest to the edge point (1, 2, 1).
  c = CalcSegmentBoxClosestPoints(Vector3d(2, 4, 1), Vector3d(2, 2, 1), box);
  EXPECT_NEAR(c.distance, 1.0, kTolerance);
  EXPECT_TRUE(CompareMatrices(c.p_box, Vector3d(1, 2, 1), kTolerance));
  // Diagonally past a corner: p(s) = (2 - 2s, 1 + 2s, 4), squared distance
  // max(0, 1 - 2s)^2 + max(0, 2s - 1)^2 + 1, least at s = 0.5 next to the corner (1, 2, 3).
  c = CalcSegmentBoxClosestPoints(Vector3d(2, 1, 4), Vector3d(0, 3, 4), box);
  EXPECT_NEAR(c.distance, 1.0, kTolerance);
  EXPECT_NEAR(c.s, 0.5, 1e-9);
  EXPECT_TRUE(CompareMatrices(c.p_box, Vector3d(1, 2, 3), 1e-9));
  // Crossing: 0, and the capsule distance is -radius.
  c = CalcSegmentBoxClosestPoints(Vector3d(-1, 1, 1), Vector3d(2, 1, 1), box);
  EXPECT_EQ(c.distance, 0.0);
  EXPECT_NEAR(CalcCapsuleBoxDistance({Vector3d(-1, 1, 1), Vector3d(2, 1, 1), 0.1}, box), -0.1,
              kTolerance);
  // A point (degenerate segment).
  c = CalcSegmentBoxClosestPoints(Vector3d(0.5, -2, 1), Vector3d(0.5, -2, 1), box);
  EXPECT_NEAR(c.distance, 2.0, kTolerance);
  // Interior minimum: the segment from (-1, -1, 4) to (3, -1, 4) is closest along x in [0, 1].
  c = CalcSegmentBoxClosestPoints(Vector3d(-1, -1, 4), Vector3d(3, -1, 4), box);
  EXPECT_NEAR(c.distance, std::sqrt(2.0), kTolerance);
  EXPECT_GE(c.s, 0.25 - kTolerance);
  EXPECT_LE(c.s, 0.5 + kTolerance);
}

TEST(CapsuleBoxTest, MatchesBruteForceSampling) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::uniform_real_distribution<double> size(0.05, 1.5);
  constexpr int kSamples = 20000;
  int touching = 0, interior = 0;
  for (int trial = 0; trial < 500; ++trial) {
    AxisAlignedBox box;
    box.min_W = Vector3d(u(rng), u(rng), u(rng)) * 0.5;
    box.max_W = box.min_W + Vector3d(size(rng), size(rng), size(rng));
    const Vector3d p0(u(rng), u(rng), u(rng));
    // Every 10th segment degenerate, every 7th short (near a face).
    Vector3d p1(u(rng), u(rng), u(rng));
    if (trial % 10 == 0) p1 = p0;
    if (trial % 7 == 0) p1 = p0 + 0.1 * Vector3d(u(rng), u(rng), u(rng));
    const SegmentBoxClosestPoints c = CalcSegmentBoxClosestPoints(p0, p1, box);
    const double brute = BruteForceSegmentBoxDistance(p0, p1, box, kSamples);
    SCOPED_TRACE("trial " + std::to_string(trial));
    // The exact minimum is at most every sample, and within half a sample spacing of the best
    // (the distance is 1-Lipschitz along the segment).
    EXPECT_LE(c.distance, brute + 1e-12);
    EXPECT_GE(c.distance, brute - 0.5 * (p1 - p0).norm() / kSamples - 1e-12);
    // Consistent closest points.
    EXPECT_GE(c.s, 0.0);
    EXPECT_LE(c.s, 1.0);
    EXPECT_TRUE(CompareMatrices(c.p_segment, p0 + c.s * (p1 - p0), 1e-12));
    EXPECT_TRUE((c.p_box.array() >= box.min_W.array() - 1e-15).all());
    EXPECT_TRUE((c.p_box.array() <= box.max_W.array() + 1e-15).all());
    EXPECT_NEAR(c.distance, (c.p_segment - c.p_box).norm(), 1e-12);
    if (c.distance == 0.0) ++touching;
    if (c.s > 1e-9 && c.s < 1 - 1e-9 && c.distance > 0) ++interior;
  }
  // The random cases cover both touching segments and minima inside the segment.
  EXPECT_GT(touching, 10);
  EXPECT_GT(interior, 10);
}

TEST(StaticCollisionTest, TableBoxAndCounting) {
  const AxisAlignedBox table = TableBox();
  EXPECT_TRUE(CompareMatrices(table.min_W, Vector3d(-0.6, -0.45, 0.0), 0.0));
  EXPECT_TRUE(CompareMatrices(table.max_W, Vector3d(0.6, 0.45, kTableHeight), 0.0));
  const double z = kTableHeight;
  const std::vector<Capsule> robot = {
      {Vector3d(0, 0, z), Vector3d(0, 0, z + 0.14), 0.08},              // link0: on the table
      {Vector3d(0.3, 0, z + 0.05), Vector3d(0.5, 0, z + 0.05), 0.065},  // 0.015 m into it
      {Vector3d(0.3, 0, z + 0.07), Vector3d(0.5, 0, z + 0.07), 0.065},  // 5 mm above
      {Vector3d(0.8, 0, 0.3), Vector3d(0.8, 0.2, 0.3), 0.06},           // beside, below top
      {Vector3d(0.7, 0.0, 0.3), Vector3d(0.55, 0.0, 0.3), 0.06},        // into the side
  };
  const std::vector<std::string> names = {"link0", "link4_b", "link5", "hand", "fingers"};
  EXPECT_EQ(CountStaticCollisions(robot, names), 2);
  const std::vector<std::string> two = {"link0", "link1"};
  EXPECT_THROW(CountStaticCollisions(robot, two), std::invalid_argument);
  // The Panda at q_ready on its base plate does not touch the table (only link0 does).
  const Vector3d p_WR = kDefaultRobotBase;
  std::vector<Capsule> ready = PandaCapsulesAt(Panda().q_ready);
  for (Capsule& c : ready) {
    c.p0 += p_WR;
    c.p1 += p_WR;
  }
  const std::vector<std::string> panda_names = PandaCapsuleNames();
  EXPECT_EQ(CountStaticCollisions(ready, panda_names), 0);
  EXPECT_LT(CalcCapsuleBoxDistance(ready[0], table), 0.0);  // link0, excluded
}

// ---- Self collisions -------------------------------------------------------------------------

TEST(SelfCollisionTest, PairRule) {
  const auto& capsules = PandaCapsules();
  auto index = [&](const std::string& name) {
    for (size_t i = 0; i < capsules.size(); ++i) {
      if (capsules[i].name == name) return static_cast<int>(i);
    }
    ADD_FAILURE() << name;
    return 0;
  };
  EXPECT_FALSE(IsSelfCollisionPair(index("link3_a"), index("link3_b")));  // same link
  EXPECT_FALSE(IsSelfCollisionPair(index("link3_b"), index("link4_a")));  // consecutive
  EXPECT_FALSE(IsSelfCollisionPair(index("link5"), index("link7")));      // the wrist
  EXPECT_FALSE(IsSelfCollisionPair(index("hand"), index("fingers")));
  EXPECT_TRUE(IsSelfCollisionPair(index("link2"), index("hand")));
  EXPECT_TRUE(IsSelfCollisionPair(index("link4_b"), index("hand")));
  EXPECT_TRUE(IsSelfCollisionPair(index("link0"), index("link2")));
  EXPECT_EQ(IsSelfCollisionPair(index("hand"), index("link2")),
            IsSelfCollisionPair(index("link2"), index("hand")));
  EXPECT_THROW(IsSelfCollisionPair(-1, 0), std::invalid_argument);
  EXPECT_THROW(IsSelfCollisionPair(0, static_cast<int>(capsules.size())), std::invalid_argument);
}

TEST(SelfCollisionTest, NoneAtReadyAndNearIt) {
  EXPECT_EQ(CountSelfCollisions(PandaCapsulesAt(Panda().q_ready)), 0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  for (int trial = 0; trial < 300; ++trial) {
    PandaVector q = Panda().q_ready;
    for (int i = 0; i < kPandaNumJoints; ++i) {
      q[i] = std::clamp(q[i] + u(rng), Panda().q_min[i], Panda().q_max[i]);
    }
    EXPECT_EQ(CountSelfCollisions(PandaCapsulesAt(q)), 0) << "trial " << trial;
  }
}

TEST(SelfCollisionTest, FoldedPosesCollide) {
  // The wrist fully flexed (q6 = 0, inside its limits): the hand lies against the forearm.
  PandaVector q = Panda().q_ready;
  q[5] = 0.0;
  EXPECT_GT(CountSelfCollisions(PandaCapsulesAt(q)), 0);
  // The elbow folded near its limit and the shoulder tipped back: the hand reaches the column.
  q << 0.44, -0.21, 0.35, -2.95, 0.19, 1.05, 0.32;
  EXPECT_GT(CountSelfCollisions(PandaCapsulesAt(q)), 0);
  // Two capsules of non-adjacent links pushed together.
  std::vector<Capsule> robot = PandaCapsulesAt(Panda().q_ready);
  const int before = CountSelfCollisions(robot);
  // The fingers (link 8) moved onto the base origin: they overlap link0 and nothing else.
  robot.back() = Sphere(Vector3d::Zero(), 0.025);
  EXPECT_EQ(CountSelfCollisions(robot), before + 1);
  robot.pop_back();
  EXPECT_THROW(CountSelfCollisions(robot), std::invalid_argument);
}

// ---- Accumulator -----------------------------------------------------------------------------

SsmAssessment Assessment(double d, bool violation, double depth) {
  SsmAssessment ssm;
  ssm.min_separation = d;
  ssm.violation = violation;
  ssm.max_violation_depth = depth;
  ssm.min_separation_by_human.assign(kNumHumanParts, d + 0.5);
  return ssm;
}

TEST(SafetyMetricsTest, ViolationSplitOnAScriptedSequence) {
  // (violation, robot moving) per step of 0.05 s:
  //   F F | T T T (moving) | T T (stopped) | F | T (stopped) | T (moving) | F
  const std::vector<std::pair<bool, bool>> script = {
      {false, true}, {false, true},  {true, true},  {true, true}, {true, true}, {true, false},
      {true, false}, {false, false}, {true, false}, {true, true}, {false, true}};
  SafetyMetrics metrics(SsmOptions{});
  const double dt = 0.05;
  for (size_t k = 0; k < script.size(); ++k) {
    SafetyStep step;
    step.t = k * dt;
    step.dt = dt;
    step.robot_moving = script[k].second;
    step.ssm = Assessment(0.3, script[k].first, script[k].first ? 0.01 * k : -0.1);
    metrics.Add(step);
  }
  const SafetySummary s = metrics.Summary({}, {}, script.size() * dt);
  EXPECT_NEAR(s.t_violation, 7 * dt, 1e-12);
  EXPECT_NEAR(s.t_violation_moving, 4 * dt, 1e-12);
  EXPECT_NEAR(s.t_intrusion_stopped, 3 * dt, 1e-12);
  EXPECT_NEAR(s.t_violation, s.t_violation_moving + s.t_intrusion_stopped, 1e-15);
  EXPECT_EQ(s.n_violation, 2);  // steps 2-6 and 8-9
  EXPECT_NEAR(s.max_violation_depth, 0.09, 1e-12);
  EXPECT_NEAR(s.violation_integral, (0.02 + 0.03 + 0.04 + 0.05 + 0.06 + 0.08 + 0.09) * dt, 1e-12);
}

TEST(SafetyMetricsTest, DP05IsTheSortedArrayPercentile) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.1, 2.0);
  SafetyMetrics metrics(SsmOptions{});
  std::vector<double> d;
  for (int k = 0; k < 137; ++k) {
    d.push_back(u(rng));
    SafetyStep step;
    step.dt = 0.01;
    step.ssm = Assessment(d.back(), false, -1);
    metrics.Add(step);
  }
  std::sort(d.begin(), d.end());
  // rank 0.05 * 136 = 6.8: between the 7th and 8th smallest.
  const double expected = d[6] + 0.8 * (d[7] - d[6]);
  const SafetySummary s = metrics.Summary({}, {}, 1.37);
  EXPECT_NEAR(s.d_p05, expected, 1e-12);
  EXPECT_GT(s.d_p05, d[6]);
  EXPECT_LT(s.d_p05, d[7]);
  EXPECT_EQ(s.d_min, d[0]);

  // One step: its d. No person (d = +infinity everywhere): +infinity.
  SafetyMetrics one(SsmOptions{});
  SafetyStep step;
  step.ssm = Assessment(0.7, false, -1);
  one.Add(step);
  EXPECT_EQ(one.Summary({}, {}, 0).d_p05, 0.7);
  SafetyMetrics none(SsmOptions{});
  step.ssm = Assessment(kInf, false, -kInf);
  none.Add(step);
  none.Add(step);
  EXPECT_EQ(none.Summary({}, {}, 0).d_p05, kInf);
}

TEST(SafetyMetricsTest, ContactsCollisionsAndScaling) {
  SsmOptions o;
  o.contact_speed_max = 0.01;
  SafetyMetrics metrics(o, 8.8);
  struct Row {
    std::vector<ContactSample> contacts;
    double robot_speed;
    int static_collisions, self_collisions;
    double alpha;
  };
  const std::vector<Row> rows = {
      {{}, 0.5, 0, 0, 1.0},
      {{{HumanPart::kTorso, 0.33}}, 0.5, 1, 0, 0.8},  // contact 1: critical (0.5 > 0.01)
      {{{HumanPart::kLeftHand, 0.2}, {HumanPart::kTorso, 0.1}}, 0.005, 2, 0, 0.0},
      {{}, 0.0, 0, 1, 0.0},
      {{{HumanPart::kRightShank, 0.1}}, 0.005, 0, 1, 0.5},  // contact 2: not critical
      {{}, 0.2, 1, 0, 1.0},
      {{{HumanPart::kTorso, 0.66}}, 0.2, 0, 1, 1.0},  // contact 3: critical
  };
  for (size_t k = 0; k < rows.size(); ++k) {
    SafetyStep step;
    step.t = 0.1 * k;
    step.dt = 0.1;
    step.ssm = Assessment(0.0, false, -0.1);
    step.ssm.max_robot_speed = rows[k].robot_speed;
    step.robot_moving = rows[k].robot_speed > 0.01;
    step.contacts = rows[k].contacts;
    step.static_collisions = rows[k].static_collisions;
    step.self_collisions = rows[k].self_collisions;
    step.alpha = rows[k].alpha;
    metrics.Add(step);
  }
  const SafetySummary s = metrics.Summary({}, {}, 0.7);
  EXPECT_EQ(s.n_contact, 3);
  EXPECT_EQ(s.n_contact_critical, 2);
  EXPECT_EQ(s.n_contact_robot_stopped, 1);  // contact 2, the robot at 0.005 m/s
  const double torso_max = CalcContactEnergyRatio(HumanPart::kTorso, 0.66, 8.8);
  EXPECT_EQ(s.contact_energy_ratio_max, torso_max);
  EXPECT_NEAR(s.contact_energy_ratio_max, 1.0, 0.016);
  const auto part = [&](HumanPart p) { return s.contact_energy_ratio_by_part[size_t(p)]; };
  EXPECT_EQ(part(HumanPart::kTorso), torso_max);
  EXPECT_EQ(part(HumanPart::kLeftHand), CalcContactEnergyRatio(HumanPart::kLeftHand, 0.2, 8.8));
  EXPECT_EQ(part(HumanPart::kRightShank), CalcContactEnergyRatio(HumanPart::kRightShank, 0.1, 8.8));
  EXPECT_EQ(part(HumanPart::kHead), 0.0);
  EXPECT_EQ(part(HumanPart::kRightHand), 0.0);
  EXPECT_EQ(s.n_collision_static, 2);  // steps 1-2 and 5
  EXPECT_EQ(s.n_collision_self, 2);    // steps 3-4 and 6
  EXPECT_NEAR(s.alpha_mean, (1.0 + 0.8 + 0.0 + 0.0 + 0.5 + 1.0 + 1.0) / 7, 1e-12);
  EXPECT_EQ(s.n_interventions, 4);
  EXPECT_NEAR(s.time_scaled_fraction, 4.0 / 7, 1e-12);
}

TEST(SafetyMetricsTest, StopsAndReroutes) {
  std::vector<StopEvent> stops(3);
  stops[0].t_trigger = 1.0;
  stops[0].cause = StopCause::kCurrentViolation;
  stops[0].t_resume = 1.5;
  stops[1].t_trigger = 2.0;
  stops[1].cause = StopCause::kPredictedNoAlternative;
  stops[1].t_resume = 3.0;
  stops[2].t_trigger = 4.0;
  stops[2].cause = StopCause::kCurrentViolation;  // still open at t_end = 4.25
  std::vector<RerouteAttempt> reroutes(3);
  reroutes[1].accepted = true;
  const SafetySummary s = SafetyMetrics(SsmOptions{}).Summary(stops, reroutes, 4.25);
  EXPECT_EQ(s.n_pstop, 3);
  EXPECT_NEAR(s.pstop_time_total, 1.75, 1e-12);
  EXPECT_NEAR(s.pstop_time_mean, 1.75 / 3, 1e-12);
  EXPECT_NEAR(s.pstop_time_max, 1.0, 1e-12);
  const auto cause = [](StopCause c) { return static_cast<size_t>(c); };
  EXPECT_EQ(s.n_pstop_by_cause[cause(StopCause::kCurrentViolation)], 2);
  EXPECT_EQ(s.n_pstop_by_cause[cause(StopCause::kPredictedNoAlternative)], 1);
  EXPECT_EQ(s.n_pstop_by_cause[cause(StopCause::kContact)], 0);
  EXPECT_NEAR(s.pstop_time_by_cause[cause(StopCause::kCurrentViolation)], 0.75, 1e-12);
  EXPECT_NEAR(s.pstop_time_by_cause[cause(StopCause::kPredictedNoAlternative)], 1.0, 1e-12);
  EXPECT_EQ(s.n_reroute_attempted, 3);
  EXPECT_EQ(s.n_reroute_accepted, 1);
  // No stops: zeros, no division by zero.
  const SafetySummary empty = SafetyMetrics(SsmOptions{}).Summary({}, {}, 1.0);
  EXPECT_EQ(empty.n_pstop, 0);
  EXPECT_EQ(empty.pstop_time_mean, 0.0);
  EXPECT_EQ(empty.alpha_mean, 1.0);
  EXPECT_EQ(empty.time_scaled_fraction, 0.0);
}

// The run loop's inline definitions (src/sim/run.cc before the metrics moved here), replayed
// on random steps: the accumulator must give the same numbers.
TEST(SafetyMetricsTest, ReproducesTheRunLoopDefinitions) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  SsmOptions o;
  const double dt = 0.02;
  SafetyMetrics metrics(o);
  // The run loop's state, as it was written there.
  double d_min = kInf, t_dmin = 0.0, t_violation = 0.0, max_violation_depth = -kInf;
  double violation_integral = 0.0, alpha_sum = 0.0;
  std::vector<double> d_min_by_part(kNumHumanParts, kInf);
  int n_violation = 0, n_contact = 0, n_contact_critical = 0, scaled_steps = 0, steps_done = 0;
  bool in_violation = false, in_contact = false;
  for (int step_index = 0; step_index < 500; ++step_index) {
    const double t = step_index * dt;
    SsmAssessment ssm;
    ssm.min_separation = u(rng) - 0.1;
    ssm.violation = u(rng) < 0.3;
    ssm.max_violation_depth = u(rng) * 0.2 - 0.1;
    ssm.max_robot_speed = u(rng) < 0.5 ? 0.0 : u(rng);
    ssm.min_separation_by_human.resize(kNumHumanParts);
    for (double& v : ssm.min_separation_by_human) v = u(rng);
    const bool contact = u(rng) < 0.2;
    const double alpha = u(rng) < 0.5 ? 1.0 : u(rng);

    // run.cc:
    if (ssm.min_separation < d_min) {
      d_min = ssm.min_separation;
      t_dmin = t;
    }
    for (int p = 0; p < kNumHumanParts && p < static_cast<int>(ssm.min_separation_by_human.size());
         ++p) {
      d_min_by_part[p] = std::min(d_min_by_part[p], ssm.min_separation_by_human[p]);
    }
    if (ssm.violation) {
      t_violation += dt;
      if (!in_violation) ++n_violation;
    }
    in_violation = ssm.violation;
    max_violation_depth = std::max(max_violation_depth, ssm.max_violation_depth);
    violation_integral += std::max(0.0, ssm.max_violation_depth) * dt;
    if (contact && !in_contact) {
      ++n_contact;
      if (ssm.max_robot_speed > o.contact_speed_max) ++n_contact_critical;
    }
    in_contact = contact;
    alpha_sum += alpha;
    if (alpha < 1.0) ++scaled_steps;
    ++steps_done;

    SafetyStep step;
    step.t = t;
    step.dt = dt;
    step.ssm = ssm;
    step.robot_moving = ssm.max_robot_speed > o.contact_speed_max;
    step.alpha = alpha;
    if (contact) step.contacts.push_back({HumanPart::kTorso, 0.1});
    metrics.Add(step);
  }
  const double t_end = steps_done * dt;
  std::vector<StopEvent> stops(2);
  stops[0].t_trigger = 1.0;
  stops[0].t_resume = 2.5;
  stops[1].t_trigger = 9.0;
  double pstop_time_total = 0.0, pstop_time_max = 0.0;
  for (const StopEvent& stop : stops) {
    const double duration = stop.Duration(t_end);
    pstop_time_total += duration;
    pstop_time_max = std::max(pstop_time_max, duration);
  }

  const SafetySummary s = metrics.Summary(stops, {}, t_end);
  EXPECT_EQ(metrics.num_steps(), steps_done);
  EXPECT_EQ(s.d_min, d_min);
  EXPECT_EQ(s.t_dmin, t_dmin);
  EXPECT_EQ(s.d_min_by_part, d_min_by_part);
  EXPECT_EQ(s.t_violation, t_violation);
  EXPECT_EQ(s.n_violation, n_violation);
  EXPECT_EQ(s.max_violation_depth, max_violation_depth);
  EXPECT_EQ(s.violation_integral, violation_integral);
  EXPECT_EQ(s.n_contact, n_contact);
  EXPECT_EQ(s.n_contact_critical, n_contact_critical);
  EXPECT_EQ(s.alpha_mean, alpha_sum / steps_done);
  EXPECT_EQ(s.time_scaled_fraction, double(scaled_steps) / steps_done);
  EXPECT_EQ(s.n_pstop, 2);
  EXPECT_EQ(s.pstop_time_total, pstop_time_total);
  EXPECT_EQ(s.pstop_time_max, pstop_time_max);
  // The random script exercises every branch.
  EXPECT_GT(n_violation, 10);
  EXPECT_GT(n_contact, 10);
  EXPECT_GT(n_contact_critical, 0);
  EXPECT_LT(n_contact_critical, n_contact);
}

// ---- JSON ------------------------------------------------------------------------------------

TEST(SafetySummaryTest, ToJsonHasEveryKeyAndNullsForInfinities) {
  const std::vector<std::string> keys = {"d_min",
                                         "t_dmin",
                                         "d_min_by_part",
                                         "d_p05",
                                         "t_violation",
                                         "t_violation_moving",
                                         "t_intrusion_stopped",
                                         "n_violation",
                                         "max_violation_depth",
                                         "violation_integral",
                                         "t_unsafe",
                                         "n_unsafe",
                                         "hindsight_margin_min",
                                         "n_contact",
                                         "n_contact_critical",
                                         "n_contact_robot_stopped",
                                         "contact_energy_ratio_max",
                                         "contact_energy_ratio_by_part",
                                         "n_collision_static",
                                         "n_collision_self",
                                         "alpha_mean",
                                         "time_scaled_fraction",
                                         "n_interventions",
                                         "n_pstop",
                                         "pstop_time_total",
                                         "pstop_time_mean",
                                         "pstop_time_max",
                                         "n_pstop_by_cause",
                                         "pstop_time_by_cause",
                                         "n_reroute_attempted",
                                         "n_reroute_accepted"};

  // A run without a person (d = +infinity) and with a moving head contact.
  SafetyMetrics metrics(SsmOptions{});
  SafetyStep step;
  step.dt = 0.1;
  step.ssm = Assessment(kInf, false, -kInf);
  step.ssm.min_separation_by_human.assign(kNumHumanParts, kInf);
  step.contacts = {{HumanPart::kHead, 0.2}, {HumanPart::kTorso, 0.3}};
  metrics.Add(step);
  std::vector<StopEvent> stops(1);
  stops[0].cause = StopCause::kContact;
  const nlohmann::json j = metrics.Summary(stops, {}, 0.1).ToJson();

  ASSERT_TRUE(j.is_object());
  for (const std::string& key : keys) EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j.size(), keys.size());
  EXPECT_TRUE(j["d_min"].is_null());
  EXPECT_TRUE(j["d_p05"].is_null());
  EXPECT_TRUE(j["max_violation_depth"].is_null());
  EXPECT_TRUE(j["hindsight_margin_min"].is_null());
  EXPECT_TRUE(j["contact_energy_ratio_max"].is_null());  // the head
  EXPECT_TRUE(j["t_dmin"].is_number());
  EXPECT_EQ(j["n_contact"], 1);

  for (const char* map : {"d_min_by_part", "contact_energy_ratio_by_part"}) {
    ASSERT_TRUE(j[map].is_object()) << map;
    EXPECT_EQ(j[map].size(), static_cast<size_t>(kNumHumanParts)) << map;
    for (int p = 0; p < kNumHumanParts; ++p) {
      EXPECT_TRUE(j[map].contains(HumanPartToString(static_cast<HumanPart>(p)))) << map;
    }
  }
  EXPECT_TRUE(j["d_min_by_part"]["left_hand"].is_null());
  EXPECT_TRUE(j["contact_energy_ratio_by_part"]["head"].is_null());
  EXPECT_EQ(j["contact_energy_ratio_by_part"]["torso"].get<double>(),
            CalcContactEnergyRatio(HumanPart::kTorso, 0.3, PandaEffectiveMass()));
  EXPECT_EQ(j["contact_energy_ratio_by_part"]["right_foot"].get<double>(), 0.0);

  for (const char* map : {"n_pstop_by_cause", "pstop_time_by_cause"}) {
    ASSERT_TRUE(j[map].is_object()) << map;
    EXPECT_EQ(j[map].size(), static_cast<size_t>(kNumStopCauses)) << map;
    for (int c = 0; c < kNumStopCauses; ++c) {
      EXPECT_TRUE(j[map].contains(StopCauseToString(static_cast<StopCause>(c)))) << map;
    }
  }
  EXPECT_EQ(j["n_pstop_by_cause"]["CONTACT"], 1);
  EXPECT_EQ(j["n_pstop_by_cause"]["CURRENT_VIOLATION"], 0);
  EXPECT_NEAR(j["pstop_time_by_cause"]["CONTACT"].get<double>(), 0.1, 1e-12);
  EXPECT_TRUE(j["n_pstop_by_cause"]["CONTACT"].is_number_integer());
}

}  // namespace
}  // namespace foresight::sim

namespace foresight::sim {
namespace {

// The executed-stop form: link speed times T_r + T_s / 2 of reach, the minimum over pairs.
TEST(HindsightExecutedStopTest, LinkSpeedTimesReachAgainstAHandCalculation) {
  const SsmOptions options;  // T_r 0.15, Z_r 0.02
  // Two robot capsules: one moves at 1 m/s 0.65 m from the hand, one at 3 m/s 0.85 m from it.
  const std::vector<Capsule> robot = {
      {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 0), 0.05},
      {Eigen::Vector3d(0, 0.6, 0), Eigen::Vector3d(0.8, 1.0, 0), 0.05}};
  const std::vector<CapsuleVelocity> velocity = {
      {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 0, 0)},
      {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 3, 0)}};  // turning: the far end is faster
  std::vector<Capsule> human(kNumHumanParts,
                             Capsule{Eigen::Vector3d(9, 9, 9), Eigen::Vector3d(9, 9, 9), 0.1});
  human[0] = Capsule{Eigen::Vector3d(0.8, 0, 0), Eigen::Vector3d(0.8, 0, 0), 0.1};
  const std::vector<std::vector<Capsule>> window = {human};
  // Robot 0: 0.65 - 1 (0.15 + 0.1) - 0.02 = 0.38. Robot 1: its segment's closest point to the
  // hand is 0.6 m away (d = 0.45), at 3 m/s: 0.45 - 0.75 - 0.02 = -0.32, the binding pair.
  const Eigen::Vector3d a(0, 0.6, 0), b(0.8, 1.0, 0);
  const double d1 =
      CalcSegmentClosestPoints(a, b, Eigen::Vector3d(0.8, 0, 0), Eigen::Vector3d(0.8, 0, 0))
          .distance -
      0.15;
  EXPECT_NEAR(CalcHindsightMargin(robot, velocity, 0.2, window, options),
              std::min(0.38, d1 - 3.0 * 0.25 - 0.02), 1e-12);
  // At rest only Z_r is left.
  const std::vector<CapsuleVelocity> rest(2);
  EXPECT_NEAR(CalcHindsightMargin(robot, rest, 0.0, window, options), std::min(0.65, d1) - 0.02,
              1e-12);
  EXPECT_THROW(CalcHindsightMargin(robot, velocity, -1.0, window, options), std::invalid_argument);
}

}  // namespace
}  // namespace foresight::sim
