// Tests src/sim/separation.cc: segment-segment closest points against analytic cases and brute
// force, signed capsule distances, the body-part table and the minimum over capsule sets.
#include "foresight/sim/separation.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "common/test_util.h"
#include "foresight/predictor/skeleton.h"

namespace foresight::sim {
namespace {

using Eigen::Vector3d;
using ::foresight::testing::CompareMatrices;

constexpr double kTolerance = 1e-12;  // m

SegmentClosestPoints Closest(const Vector3d& a0, const Vector3d& a1, const Vector3d& b0,
                             const Vector3d& b1) {
  return CalcSegmentClosestPoints(a0, a1, b0, b1);
}

// The points must lie on their segments at the reported parameters, and their gap must be the
// reported distance.
void ExpectConsistent(const SegmentClosestPoints& c, const Vector3d& a0, const Vector3d& a1,
                      const Vector3d& b0, const Vector3d& b1) {
  EXPECT_GE(c.s, 0.0);
  EXPECT_LE(c.s, 1.0);
  EXPECT_GE(c.t, 0.0);
  EXPECT_LE(c.t, 1.0);
  EXPECT_TRUE(CompareMatrices(c.p_a, a0 + c.s * (a1 - a0), kTolerance));
  EXPECT_TRUE(CompareMatrices(c.p_b, b0 + c.t * (b1 - b0), kTolerance));
  EXPECT_NEAR(c.distance, (c.p_a - c.p_b).norm(), kTolerance);
}

TEST(SegmentClosestPointsTest, CrossingSegmentsTouch) {
  // Two segments crossing at (0.5, 0, 0).
  const Vector3d a0(0, 0, 0), a1(1, 0, 0), b0(0.5, -1, 0), b1(0.5, 1, 0);
  const auto c = Closest(a0, a1, b0, b1);
  ExpectConsistent(c, a0, a1, b0, b1);
  EXPECT_NEAR(c.distance, 0.0, kTolerance);
  EXPECT_NEAR(c.s, 0.5, kTolerance);
  EXPECT_NEAR(c.t, 0.5, kTolerance);
}

TEST(SegmentClosestPointsTest, SkewSegmentsInterior) {
  // a along x at z = 0, b along y at z = 0.3: closest (0.2, 0, 0) and (0.2, 0, 0.3).
  const Vector3d a0(-1, 0, 0), a1(1, 0, 0), b0(0.2, -2, 0.3), b1(0.2, 2, 0.3);
  const auto c = Closest(a0, a1, b0, b1);
  ExpectConsistent(c, a0, a1, b0, b1);
  EXPECT_NEAR(c.distance, 0.3, kTolerance);
  EXPECT_TRUE(CompareMatrices(c.p_a, Vector3d(0.2, 0, 0), kTolerance));
  EXPECT_TRUE(CompareMatrices(c.p_b, Vector3d(0.2, 0, 0.3), kTolerance));
  EXPECT_NEAR(c.s, 0.6, kTolerance);
  EXPECT_NEAR(c.t, 0.5, kTolerance);
}

TEST(SegmentClosestPointsTest, SkewSegmentsClampedToEndpoints) {
  // dist^2 = (3 - x)^2 + y^2 + 1 for x in [0, 1] on a and y in [1, 3] on b: the minimum is at
  // the ends a1 = (1, 0, 0) and b0 = (3, 1, 1), sqrt(6).
  const Vector3d a0(0, 0, 0), a1(1, 0, 0), b0(3, 1, 1), b1(3, 3, 1);
  const auto c = Closest(a0, a1, b0, b1);
  ExpectConsistent(c, a0, a1, b0, b1);
  EXPECT_NEAR(c.s, 1.0, kTolerance);
  EXPECT_NEAR(c.t, 0.0, kTolerance);
  EXPECT_NEAR(c.distance, std::sqrt(4.0 + 1.0 + 1.0), kTolerance);
}

TEST(SegmentClosestPointsTest, ParallelOverlappingSegments) {
  // Parallel along x, 0.5 apart in y, overlapping on x in [0.5, 1]: distance 0.5.
  const Vector3d a0(0, 0, 0), a1(1, 0, 0), b0(0.5, 0.5, 0), b1(2, 0.5, 0);
  const auto c = Closest(a0, a1, b0, b1);
  ExpectConsistent(c, a0, a1, b0, b1);
  EXPECT_NEAR(c.distance, 0.5, kTolerance);
  EXPECT_NEAR(c.p_a.x(), c.p_b.x(), kTolerance);  // a perpendicular pair
}

TEST(SegmentClosestPointsTest, ParallelDisjointSegments) {
  // Collinear-ish parallel segments with a gap along x: closest are a1 and b0.
  const Vector3d a0(0, 0, 0), a1(1, 0, 0), b0(2, 0.3, 0), b1(3, 0.3, 0);
  const auto c = Closest(a0, a1, b0, b1);
  ExpectConsistent(c, a0, a1, b0, b1);
  EXPECT_NEAR(c.distance, std::hypot(1.0, 0.3), kTolerance);
  EXPECT_TRUE(CompareMatrices(c.p_a, a1, kTolerance));
  EXPECT_TRUE(CompareMatrices(c.p_b, b0, kTolerance));
}

TEST(SegmentClosestPointsTest, AntiparallelSegments) {
  const Vector3d a0(0, 0, 0), a1(1, 0, 0), b0(3, 0.2, 0), b1(1.5, 0.2, 0);
  const auto c = Closest(a0, a1, b0, b1);
  ExpectConsistent(c, a0, a1, b0, b1);
  EXPECT_NEAR(c.distance, std::hypot(0.5, 0.2), kTolerance);
}

TEST(SegmentClosestPointsTest, CollinearOverlapIsZero) {
  const Vector3d a0(0, 0, 0), a1(1, 0, 0), b0(0.5, 0, 0), b1(1.5, 0, 0);
  EXPECT_NEAR(Closest(a0, a1, b0, b1).distance, 0.0, kTolerance);
}

TEST(SegmentClosestPointsTest, PointAgainstSegment) {
  const Vector3d p(0.3, 0.4, 0);
  const Vector3d b0(0, 0, 0), b1(1, 0, 0);
  // Point as a degenerate first segment, projecting inside b.
  auto c = Closest(p, p, b0, b1);
  ExpectConsistent(c, p, p, b0, b1);
  EXPECT_NEAR(c.distance, 0.4, kTolerance);
  EXPECT_NEAR(c.t, 0.3, kTolerance);
  // And as the second argument, projecting beyond the end.
  const Vector3d q(-0.3, 0.4, 0);
  c = Closest(b0, b1, q, q);
  ExpectConsistent(c, b0, b1, q, q);
  EXPECT_NEAR(c.distance, 0.5, kTolerance);
  EXPECT_NEAR(c.s, 0.0, kTolerance);
}

TEST(SegmentClosestPointsTest, TwoPoints) {
  const Vector3d p(1, 2, 3), q(4, 6, 3);
  const auto c = Closest(p, p, q, q);
  EXPECT_NEAR(c.distance, 5.0, kTolerance);
}

TEST(SegmentClosestPointsTest, CoincidentSegments) {
  const Vector3d a0(0.1, 0.2, 0.3), a1(0.4, -0.2, 0.9);
  EXPECT_NEAR(Closest(a0, a1, a0, a1).distance, 0.0, kTolerance);
  EXPECT_NEAR(Closest(a0, a1, a1, a0).distance, 0.0, kTolerance);
}

// Distance of point p to segment b0-b1 by projection (simple, independent of the code under
// test).
double PointSegmentDistance(const Vector3d& p, const Vector3d& b0, const Vector3d& b1) {
  const Vector3d d = b1 - b0;
  const double t =
      d.squaredNorm() > 0 ? std::clamp((p - b0).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
  return (p - (b0 + t * d)).norm();
}

// Brute force: the minimum over dense samples of a of the exact distance to b is never below
// the computed distance and exceeds it by at most the sampling resolution on a.
TEST(SegmentClosestPointsTest, MatchesBruteForceOnRandomSegmentsAndIsSymmetric) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> coord(-1.0, 1.0);
  auto random_point = [&] { return Vector3d(coord(rng), coord(rng), coord(rng)); };
  constexpr int kSamples = 2000;
  for (int trial = 0; trial < 300; ++trial) {
    const Vector3d a0 = random_point();
    Vector3d a1 = random_point();
    const Vector3d b0 = random_point();
    Vector3d b1 = random_point();
    if (trial % 10 == 1) b1 = b0 + (a1 - a0) * 0.7;           // parallel
    if (trial % 10 == 2) a1 = a0;                             // a point
    if (trial % 10 == 3) b1 = b0 + (a1 - a0) * (1.0 + 1e-9);  // nearly parallel
    if (trial % 10 == 4) b1 = b0;                             // b a point
    const auto c = Closest(a0, a1, b0, b1);
    ExpectConsistent(c, a0, a1, b0, b1);
    double brute = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= kSamples; ++i) {
      const Vector3d p = a0 + (a1 - a0) * (static_cast<double>(i) / kSamples);
      brute = std::min(brute, PointSegmentDistance(p, b0, b1));
    }
    const double resolution = (a1 - a0).norm() / kSamples;
    EXPECT_LE(c.distance, brute + 1e-12) << "trial " << trial;
    EXPECT_GE(c.distance, brute - resolution - 1e-12) << "trial " << trial;  // + rounding
    const auto swapped = Closest(b0, b1, a0, a1);
    EXPECT_NEAR(swapped.distance, c.distance, 1e-12) << "trial " << trial;
    // Reversing a segment's direction changes nothing either.
    EXPECT_NEAR(Closest(a1, a0, b1, b0).distance, c.distance, 1e-12) << "trial " << trial;
  }
}

TEST(CapsuleDistanceTest, SubtractsRadiiAndGoesNegativeOnOverlap) {
  Capsule a{Vector3d(0, 0, 0), Vector3d(1, 0, 0), 0.1};
  Capsule b{Vector3d(0.5, 0.5, -1), Vector3d(0.5, 0.5, 1), 0.15};
  EXPECT_NEAR(CalcCapsuleDistance(a, b).distance, 0.5 - 0.25, kTolerance);
  b.radius = 0.6;  // overlapping by 0.2
  const CapsuleDistance d = CalcCapsuleDistance(a, b);
  EXPECT_NEAR(d.distance, -0.2, kTolerance);
  EXPECT_TRUE(CompareMatrices(d.p_a, Vector3d(0.5, 0, 0), kTolerance));
  EXPECT_TRUE(CompareMatrices(d.p_b, Vector3d(0.5, 0.5, 0), kTolerance));
  EXPECT_NEAR(CalcCapsuleDistance(b, a).distance, d.distance, kTolerance);
}

TEST(CapsuleDistanceTest, SpheresAreCentreDistanceMinusRadii) {
  const Capsule a{Vector3d(0, 0, 0), Vector3d(0, 0, 0), 0.12};
  const Capsule b{Vector3d(0.3, 0.4, 0), Vector3d(0.3, 0.4, 0), 0.1};
  EXPECT_NEAR(CalcCapsuleDistance(a, b).distance, 0.5 - 0.22, kTolerance);
}

// A tapered capsule is the union of the balls (c(t), r(t)) along its axis; outside it, the
// distance is min over t of |p - c(t)| - r(t), here by dense sampling.
double BruteForceTaperedDistance(const Vector3d& p, const Capsule& c) {
  double best = std::numeric_limits<double>::infinity();
  constexpr int kSamples = 20000;
  for (int i = 0; i <= kSamples; ++i) {
    const double t = static_cast<double>(i) / kSamples;
    const Vector3d centre = c.p0 + t * (c.p1 - c.p0);
    best = std::min(best, (p - centre).norm() - ((1 - t) * c.radius0() + t * c.radius1()));
  }
  return best;
}

Capsule RandomTaperedCapsule(std::mt19937* rng) {
  std::uniform_real_distribution<double> pos(-0.5, 0.5), rad(0.0, 0.4);
  const double r0 = rad(*rng), r1 = rad(*rng);
  Capsule c{Vector3d(pos(*rng), pos(*rng), pos(*rng)), Vector3d(pos(*rng), pos(*rng), pos(*rng)),
            std::max(r0, r1)};
  c.shrink0 = c.radius - r0;
  c.shrink1 = c.radius - r1;
  return c;
}

TEST(TaperedCapsuleTest, KnownPointDistances) {
  // Balls of radius 0.3 at the origin and 0.1 at (1, 0, 0): sin phi = 0.2.
  Capsule c{Vector3d::Zero(), Vector3d(1, 0, 0), 0.3};
  c.shrink1 = 0.2;
  ASSERT_TRUE(c.tapered());
  EXPECT_DOUBLE_EQ(c.radius1(), 0.1);
  const double cos_phi = std::sqrt(1 - 0.04);
  double t = -1;
  // Beside the middle: the distance to the tangent line, y sin phi + x cos phi - r0.
  EXPECT_NEAR(CalcPointCapsuleDistance(Vector3d(0.5, 1, 0), c, &t), 0.5 * 0.2 + cos_phi - 0.3,
              1e-14);
  EXPECT_GT(t, 0.0);
  EXPECT_LT(t, 1.0);
  // Behind the large end and beyond the small one: the end balls.
  EXPECT_NEAR(CalcPointCapsuleDistance(Vector3d(-1, 0, 0), c, &t), 0.7, 1e-14);
  EXPECT_EQ(t, 0.0);
  EXPECT_NEAR(CalcPointCapsuleDistance(Vector3d(2, 0, 0), c, &t), 0.9, 1e-14);
  EXPECT_EQ(t, 1.0);
  // On the axis inside: negative.
  EXPECT_LT(CalcPointCapsuleDistance(Vector3d(0.5, 0, 0), c), 0.0);
  // One ball containing the other is that ball.
  Capsule nested{Vector3d::Zero(), Vector3d(0.1, 0, 0), 0.5};
  nested.shrink1 = 0.45;
  EXPECT_NEAR(CalcPointCapsuleDistance(Vector3d(0, 2, 0), nested), 1.5, 1e-14);
}

TEST(TaperedCapsuleTest, PointDistanceIsTheUnionOfBallsOutsideAndNegativeInside) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> pos(-0.8, 0.8);
  int outside = 0, inside = 0;
  for (int n = 0; n < 400; ++n) {
    const Capsule c = RandomTaperedCapsule(&rng);
    const Vector3d p(pos(rng), pos(rng), pos(rng));
    double t = -1;
    const double d = CalcPointCapsuleDistance(p, c, &t);
    const double brute = BruteForceTaperedDistance(p, c);
    if (brute > 1e-6) {
      ++outside;
      EXPECT_NEAR(d, brute, 1e-6) << n;
      // The ball at t attains it.
      const Vector3d centre = c.p0 + t * (c.p1 - c.p0);
      EXPECT_NEAR((p - centre).norm() - ((1 - t) * c.radius0() + t * c.radius1()), d, 1e-9);
    } else if (brute < -1e-6) {
      ++inside;
      EXPECT_LT(d, 0.0) << n;
    }
  }
  EXPECT_GT(outside, 100);
  EXPECT_GT(inside, 10);
}

TEST(TaperedCapsuleTest, CapsuleDistanceMatchesBruteForceAndBoundsIt) {
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> pos(-1.0, 1.0), rad(0.0, 0.15);
  for (int n = 0; n < 200; ++n) {
    const Capsule cone = RandomTaperedCapsule(&rng);
    const Capsule plain{Vector3d(pos(rng), pos(rng), pos(rng)),
                        Vector3d(pos(rng), pos(rng), pos(rng)), rad(rng)};
    // Brute force over the plain axis with the (tested) exact point distance.
    double brute = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= 4000; ++i) {
      const double s = i / 4000.0;
      brute = std::min(brute, CalcPointCapsuleDistance(plain.p0 + s * (plain.p1 - plain.p0), cone));
    }
    brute -= plain.radius;
    const CapsuleDistance d = CalcCapsuleDistance(plain, cone);
    EXPECT_LE(d.distance, brute + 1e-12) << n;
    EXPECT_GE(d.distance, brute - 1e-6) << n;
    EXPECT_NEAR(CalcCapsuleDistance(cone, plain).distance, d.distance, 1e-12);
    EXPECT_LE(CalcCapsuleDistanceLowerBound(plain, cone), d.distance + 1e-12);
    // The tapered capsule lies inside its plain bounding capsule and contains the plain one of
    // its smaller radius.
    const Capsule bound{cone.p0, cone.p1, cone.radius};
    const Capsule inner{cone.p0, cone.p1, std::min(cone.radius0(), cone.radius1())};
    EXPECT_GE(d.distance, CalcCapsuleDistance(plain, bound).distance - 1e-12);
    EXPECT_LE(d.distance, CalcCapsuleDistance(plain, inner).distance + 1e-12);
  }
}

TEST(HumanPartTest, NamesRoundTrip) {
  for (int i = 0; i < kNumHumanParts; ++i) {
    const auto part = static_cast<HumanPart>(i);
    HumanPart back = HumanPart::kHead;
    ASSERT_TRUE(StringToHumanPart(HumanPartToString(part), &back));
    EXPECT_EQ(back, part);
  }
  HumanPart untouched = HumanPart::kTorso;
  EXPECT_FALSE(StringToHumanPart("tail", &untouched));
  EXPECT_EQ(untouched, HumanPart::kTorso);
  EXPECT_STREQ(HumanPartToString(HumanPart::kRightForearm), "right_forearm");
}

TEST(HumanPartTest, TableMatchesSafetySpec) {
  const auto table = HumanPartTable();
  ASSERT_EQ(static_cast<int>(table.size()), kNumHumanParts);
  for (int i = 0; i < kNumHumanParts; ++i) EXPECT_EQ(static_cast<int>(table[i].part), i);
  // safety.md 1.2 with the H3.6M ids of evaluation.md section 3.
  auto expect_row = [&](HumanPart part, int from, int to) {
    const HumanPartSpec& row = table[static_cast<int>(part)];
    EXPECT_EQ(row.joint_from, from) << HumanPartToString(part);
    EXPECT_EQ(row.joint_to, to) << HumanPartToString(part);
  };
  expect_row(HumanPart::kHead, 14, 14);
  expect_row(HumanPart::kTorso, 0, 13);
  expect_row(HumanPart::kLeftUpperArm, 17, 18);
  expect_row(HumanPart::kLeftForearm, 18, 19);
  expect_row(HumanPart::kLeftHand, 19, 19);
  expect_row(HumanPart::kRightUpperArm, 25, 26);
  expect_row(HumanPart::kRightForearm, 26, 27);
  expect_row(HumanPart::kRightHand, 27, 27);
  expect_row(HumanPart::kLeftThigh, 6, 7);
  expect_row(HumanPart::kLeftShank, 7, 8);
  expect_row(HumanPart::kLeftFoot, 8, 9);
  expect_row(HumanPart::kRightThigh, 1, 2);
  expect_row(HumanPart::kRightShank, 2, 3);
  expect_row(HumanPart::kRightFoot, 3, 4);
  const HumanBodyOptions options;
  EXPECT_EQ(HumanPartRadius(HumanPart::kHead, options), 0.12);
  EXPECT_EQ(HumanPartRadius(HumanPart::kTorso, options), 0.22);
  EXPECT_EQ(HumanPartRadius(HumanPart::kRightUpperArm, options), 0.10);
  EXPECT_EQ(HumanPartRadius(HumanPart::kLeftForearm, options), 0.066);
  EXPECT_EQ(HumanPartRadius(HumanPart::kLeftHand, options), 0.10);
  EXPECT_EQ(HumanPartRadius(HumanPart::kLeftThigh, options), 0.09);
  EXPECT_EQ(HumanPartRadius(HumanPart::kRightShank, options), 0.07);
  EXPECT_EQ(HumanPartRadius(HumanPart::kRightFoot, options), 0.06);
}

TEST(HumanCapsulesTest, BuildsCapsulesFromJointColumns) {
  Eigen::Matrix3Xd p_WJ(3, 32);
  for (int j = 0; j < 32; ++j) p_WJ.col(j) = Vector3d(j, 10.0 * j, 100.0 * j);
  HumanBodyOptions options;
  options.torso_radius = 0.3;
  const auto capsules = CalcHumanCapsules(p_WJ, options);
  ASSERT_EQ(static_cast<int>(capsules.size()), kNumHumanParts);
  const Capsule& torso = capsules[static_cast<int>(HumanPart::kTorso)];
  EXPECT_TRUE(CompareMatrices(torso.p0, p_WJ.col(0), 0.0));
  EXPECT_TRUE(CompareMatrices(torso.p1, p_WJ.col(13), 0.0));
  EXPECT_EQ(torso.radius, 0.3);
  const Capsule& hand = capsules[static_cast<int>(HumanPart::kRightHand)];
  EXPECT_TRUE(CompareMatrices(hand.p0, p_WJ.col(27), 0.0));
  EXPECT_TRUE(CompareMatrices(hand.p1, p_WJ.col(27), 0.0));
}

TEST(HumanCapsulesTest, RejectsWrongShapeAndBadRadii) {
  const Eigen::Matrix3Xd p_WJ = Eigen::Matrix3Xd::Zero(3, 17);
  EXPECT_THROW(CalcHumanCapsules(p_WJ), std::invalid_argument);
  HumanBodyOptions options;
  options.hand_radius = -0.1;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, ::testing::HasSubstr("HumanBodyOptions::hand_radius = -0.1"));
  EXPECT_THROW(CalcHumanCapsules(Eigen::Matrix3Xd::Zero(3, 32), options), std::invalid_argument);
}

TEST(MinSeparationTest, FindsClosestPairPerPartMinimaAndDirection) {
  // Two robot capsules along z at x = 0 and x = 1; two human spheres.
  const std::vector<Capsule> robot = {
      {Vector3d(0, 0, 0), Vector3d(0, 0, 1), 0.05},
      {Vector3d(1, 0, 0), Vector3d(1, 0, 1), 0.05},
  };
  const std::vector<Capsule> human = {
      {Vector3d(0.5, 0, 0.5), Vector3d(0.5, 0, 0.5), 0.1},  // 0.45 - 0.05 - 0.1 = 0.35 from both
      {Vector3d(1.3, 0, 2.0), Vector3d(1.3, 0, 2.0), 0.1},  // nearest robot 1 end (1, 0, 1)
  };
  const SeparationResult r = CalcMinSeparation(robot, human);
  const double d1 = std::hypot(0.3, 1.0) - 0.15;
  ASSERT_EQ(r.min_separation_by_human.size(), 2u);
  EXPECT_NEAR(r.min_separation_by_human[0], 0.35, kTolerance);
  EXPECT_NEAR(r.min_separation_by_human[1], d1, kTolerance);
  EXPECT_NEAR(r.min_separation, 0.35, kTolerance);
  EXPECT_EQ(r.robot_index, 0);  // the first of the equal pairs
  EXPECT_EQ(r.human_index, 0);
  EXPECT_TRUE(CompareMatrices(r.p_W_robot, Vector3d(0, 0, 0.5), kTolerance));
  EXPECT_TRUE(CompareMatrices(r.p_W_human, Vector3d(0.5, 0, 0.5), kTolerance));
  EXPECT_TRUE(CompareMatrices(r.n_W, Vector3d(1, 0, 0), kTolerance));

  std::vector<PairSeparation> pairs;
  CalcPairSeparations(robot, human, &pairs);
  ASSERT_EQ(pairs.size(), 4u);
  EXPECT_EQ(pairs[3].robot_index, 1);
  EXPECT_EQ(pairs[3].human_index, 1);
  EXPECT_NEAR(pairs[3].distance, d1, kTolerance);
  EXPECT_NEAR(pairs[3].s_robot, 1.0, kTolerance);
}

TEST(MinSeparationTest, EmptySetsGiveInfinity) {
  const std::vector<Capsule> robot = {{Vector3d::Zero(), Vector3d::UnitZ(), 0.1}};
  const SeparationResult r = CalcMinSeparation(robot, {});
  EXPECT_TRUE(std::isinf(r.min_separation));
  EXPECT_EQ(r.robot_index, -1);
}

}  // namespace
}  // namespace foresight::sim

namespace foresight::sim {
namespace {

TEST(HumanPartTest, JointIdsNameTheSkeletonsJoints) {
  const Skeleton& skeleton = H36mSkeleton();
  auto name = [&](int j) { return skeleton.name.at(j); };
  const auto table = HumanPartTable();
  auto row = [&](HumanPart part) { return table[static_cast<int>(part)]; };
  EXPECT_EQ(name(row(HumanPart::kHead).joint_from), "Head");
  EXPECT_EQ(name(row(HumanPart::kTorso).joint_from), "Hips");
  EXPECT_EQ(name(row(HumanPart::kTorso).joint_to), "Neck");
  for (const char* side : {"Left", "Right"}) {
    const bool left = std::string(side) == "Left";
    const auto upper = row(left ? HumanPart::kLeftUpperArm : HumanPart::kRightUpperArm);
    const auto fore = row(left ? HumanPart::kLeftForearm : HumanPart::kRightForearm);
    const auto hand = row(left ? HumanPart::kLeftHand : HumanPart::kRightHand);
    const auto thigh = row(left ? HumanPart::kLeftThigh : HumanPart::kRightThigh);
    const auto shank = row(left ? HumanPart::kLeftShank : HumanPart::kRightShank);
    const auto foot = row(left ? HumanPart::kLeftFoot : HumanPart::kRightFoot);
    const std::string s = side;
    EXPECT_EQ(name(upper.joint_from), s + "Arm");
    EXPECT_EQ(name(upper.joint_to), s + "ForeArm");
    EXPECT_EQ(name(fore.joint_from), s + "ForeArm");
    EXPECT_EQ(name(fore.joint_to), s + "Hand");
    EXPECT_EQ(name(hand.joint_from), s + "Hand");
    EXPECT_EQ(name(thigh.joint_from), s + "UpLeg");
    EXPECT_EQ(name(thigh.joint_to), s + "Leg");
    EXPECT_EQ(name(shank.joint_from), s + "Leg");
    EXPECT_EQ(name(shank.joint_to), s + "Foot");
    EXPECT_EQ(name(foot.joint_from), s + "Foot");
    EXPECT_EQ(name(foot.joint_to), s + "ToeBase");
  }
}

}  // namespace
}  // namespace foresight::sim
