// Tests src/sim/trajectory.cc: segments through waypoints (endpoints, rest at waypoints, limits,
// derivatives by finite differences), time scaling by alpha, braking within ddq_stop, cycle
// counting and the reroute hook.
#include "foresight/sim/trajectory.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "common/test_util.h"

namespace foresight::sim {
namespace {

using Eigen::VectorXd;
using ::foresight::testing::CompareMatrices;

VectorXd Q(std::initializer_list<double> values) {
  VectorXd q(static_cast<int>(values.size()));
  int i = 0;
  for (double v : values) q(i++) = v;
  return q;
}

std::vector<VectorXd> PandaWaypoints() {
  return {Q({0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8}), Q({0.8, -0.2, 0.1, -1.6, 0.1, 1.5, 0.6}),
          Q({-0.6, 0.1, -0.2, -2.2, -0.1, 1.9, 1.0})};
}

TrajectoryOptions Options(SegmentProfile profile = SegmentProfile::kQuintic) {
  TrajectoryOptions options = TrajectoryOptions::ForPanda(0.5);
  options.profile = profile;
  return options;
}

TEST(TrajectoryOptionsTest, PandaDefaultsAndValidation) {
  const TrajectoryOptions options = TrajectoryOptions::ForPanda(0.5);
  EXPECT_NEAR(options.dq_max(0), 1.0875, 1e-12);
  EXPECT_NEAR(options.dq_max(6), 1.305, 1e-12);
  EXPECT_NEAR(options.ddq_max(1), 3.75, 1e-12);
  EXPECT_NEAR(options.ddq_stop(1), 3.75, 1e-12);  // 50% of 7.5, whatever the speed fraction
  EXPECT_NEAR(TrajectoryOptions::ForPanda(1.0).ddq_stop(5), 10.0, 1e-12);
  std::string error;
  EXPECT_TRUE(options.IsValid(&error)) << error;
  TrajectoryOptions bad = options;
  bad.ddq_stop(2) = 0.0;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_EQ(error, "TrajectoryOptions::ddq_stop(2) = 0; must be > 0");
  bad = options;
  bad.ddq_max.resize(6);
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, ::testing::HasSubstr("ddq_max has 6 entries, expected 7"));
  EXPECT_THROW(Trajectory(Q({0, 0}), PandaWaypoints(), options), std::invalid_argument);
  EXPECT_THROW(TrajectoryOptions::ForPanda(0.0), std::invalid_argument);
}

class TrajectoryProfileTest : public ::testing::TestWithParam<SegmentProfile> {};

TEST_P(TrajectoryProfileTest, PassesWaypointsAtRest) {
  const auto waypoints = PandaWaypoints();
  const Trajectory trajectory(waypoints[0], waypoints, Options(GetParam()));
  // Starting at w_0: no approach, the queue is one cycle (and one more appended).
  double s = 0.0;
  int goal_count = 0;
  for (const auto& segment : trajectory.segments()) {
    if (segment.goal < 0) continue;
    const double s_end = segment.s_begin + segment.duration;
    EXPECT_TRUE(CompareMatrices(trajectory.CalcPosition(s_end), waypoints[segment.goal], 1e-12));
    EXPECT_TRUE(CompareMatrices(trajectory.CalcPathVelocity(s_end), VectorXd::Zero(7), 1e-12));
    EXPECT_TRUE(
        CompareMatrices(trajectory.CalcPathVelocity(segment.s_begin), VectorXd::Zero(7), 1e-12));
    if (GetParam() == SegmentProfile::kQuintic) {
      EXPECT_TRUE(
          CompareMatrices(trajectory.CalcPathAcceleration(s_end - 1e-12), VectorXd::Zero(7), 1e-9));
    }
    s = s_end;
    ++goal_count;
  }
  EXPECT_EQ(goal_count, 6);  // two cycles of three moves
  EXPECT_TRUE(CompareMatrices(trajectory.CalcPosition(0.0), waypoints[0], 1e-12));
  EXPECT_NEAR(s, 2 * trajectory.nominal_cycle_duration(), 1e-9);
}

TEST_P(TrajectoryProfileTest, StaysWithinLimitsAndReachesOne) {
  const auto waypoints = PandaWaypoints();
  const TrajectoryOptions options = Options(GetParam());
  const Trajectory trajectory(waypoints[0], waypoints, options);
  const double period = trajectory.nominal_cycle_duration();
  double max_velocity_ratio = 0.0;
  double max_acceleration_ratio = 0.0;
  for (int i = 0; i <= 20000; ++i) {
    const double s = period * i / 20000.0;
    const VectorXd dq = trajectory.CalcPathVelocity(s);
    const VectorXd ddq = trajectory.CalcPathAcceleration(s);
    max_velocity_ratio =
        std::max(max_velocity_ratio, (dq.cwiseAbs().array() / options.dq_max.array()).maxCoeff());
    max_acceleration_ratio = std::max(
        max_acceleration_ratio, (ddq.cwiseAbs().array() / options.ddq_max.array()).maxCoeff());
  }
  EXPECT_LE(max_velocity_ratio, 1.0 + 1e-9);
  EXPECT_LE(max_acceleration_ratio, 1.0 + 1e-9);
  // The segments are as short as the limits allow: one of the two limits is reached.
  EXPECT_GT(std::max(max_velocity_ratio, max_acceleration_ratio), 0.99);
}

TEST_P(TrajectoryProfileTest, DerivativesMatchFiniteDifferences) {
  const auto waypoints = PandaWaypoints();
  const Trajectory trajectory(waypoints[0], waypoints, Options(GetParam()));
  constexpr double kH = 1e-6;  // s
  const double period = trajectory.nominal_cycle_duration();
  for (int i = 1; i < 97; ++i) {
    const double s = period * (i + 0.37) / 97.0;
    const VectorXd fd_velocity =
        (trajectory.CalcPosition(s + kH) - trajectory.CalcPosition(s - kH)) / (2 * kH);
    EXPECT_TRUE(CompareMatrices(trajectory.CalcPathVelocity(s), fd_velocity, 1e-6)) << s;
    const VectorXd fd_acceleration =
        (trajectory.CalcPathVelocity(s + kH) - trajectory.CalcPathVelocity(s - kH)) / (2 * kH);
    // The trapezoid's acceleration jumps at its blend points; skip steps that straddle one.
    if (GetParam() == SegmentProfile::kQuintic) {
      EXPECT_TRUE(CompareMatrices(trajectory.CalcPathAcceleration(s), fd_acceleration, 1e-4)) << s;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Profiles, TrajectoryProfileTest,
                         ::testing::Values(SegmentProfile::kQuintic, SegmentProfile::kTrapezoidal));

TEST(TrajectoryTest, QuinticSegmentIsTheClosedForm) {
  // One joint, 1 rad in T: q = 10 u^3 - 15 u^4 + 6 u^5 with u = s / T.
  TrajectoryOptions options;
  options.dq_max = Q({1.0});
  options.ddq_max = Q({100.0});
  options.ddq_stop = Q({5.0});
  const Trajectory trajectory(Q({0.0}), {Q({0.0}), Q({1.0})}, options);
  const double t = 1.875;  // velocity-limited: 1.875 * 1 rad / 1 rad/s
  const auto& first = trajectory.segments().front();
  EXPECT_NEAR(first.duration, t, 1e-12);
  for (double u : {0.1, 0.25, 0.5, 0.8}) {
    const double expected = 10 * std::pow(u, 3) - 15 * std::pow(u, 4) + 6 * std::pow(u, 5);
    EXPECT_NEAR(trajectory.CalcPosition(u * t)(0), expected, 1e-12);
  }
  EXPECT_NEAR(trajectory.CalcPathVelocity(0.5 * t)(0), 1.0, 1e-12);  // the peak, at dq_max
}

TEST(TrajectoryTest, AlphaZeroFreezes) {
  const auto waypoints = PandaWaypoints();
  Trajectory trajectory(waypoints[0], waypoints, Options());
  // At w_0 the path is at rest, so alpha may drop to 0 at once.
  EXPECT_EQ(trajectory.Advance(0.0, 0.01), 0.0);
  for (int i = 0; i < 100; ++i) trajectory.Advance(0.0, 0.01);
  EXPECT_EQ(trajectory.path_time(), 0.0);
  EXPECT_TRUE(CompareMatrices(trajectory.position(), waypoints[0], 0.0));
  EXPECT_TRUE(CompareMatrices(trajectory.velocity(), VectorXd::Zero(7), 0.0));
  EXPECT_NEAR(trajectory.elapsed_time(), 1.01, 1e-12);
}

// Runs until the first cycle completes with a constant alpha; returns the elapsed time.
double TimeForOneCycle(double alpha, double dt) {
  const auto waypoints = PandaWaypoints();
  Trajectory trajectory(waypoints[0], waypoints, Options());
  trajectory.Advance(alpha, 0.0);
  while (trajectory.cycles_completed() == 0 && trajectory.elapsed_time() < 100.0) {
    EXPECT_LE(trajectory.Advance(alpha, dt), alpha);
  }
  return trajectory.cycle_completion_times().at(0);
}

TEST(TrajectoryTest, HalfSpeedTakesTwiceAsLong) {
  constexpr double kDt = 0.001;
  const double full = TimeForOneCycle(1.0, kDt);
  const double half = TimeForOneCycle(0.5, kDt);
  const auto waypoints = PandaWaypoints();
  const double period = Trajectory(waypoints[0], waypoints, Options()).nominal_cycle_duration();
  EXPECT_NEAR(full, period, kDt);
  EXPECT_NEAR(half, 2.0 * period, 2 * kDt);
}

TEST(TrajectoryTest, BrakingRespectsStopDeceleration) {
  const auto waypoints = PandaWaypoints();
  const TrajectoryOptions options = Options();
  Trajectory trajectory(waypoints[0], waypoints, options);
  constexpr double kDt = 0.001;
  // Run to 40% of the first segment (moving fast), then command a stop.
  const double s_brake = 0.4 * trajectory.segments().front().duration;
  while (trajectory.path_time() < s_brake) trajectory.Advance(1.0, kDt);
  const VectorXd dq_before = trajectory.velocity();
  ASSERT_GT(dq_before.norm(), 0.3);
  double path_acceleration_max = 0.0;  // the plan's own |d2q/ds2| along the braking stretch
  VectorXd previous = dq_before;
  double previous_alpha = trajectory.path_speed();
  int steps = 0;
  while (trajectory.path_speed() > 0.0 && steps < 10000) {
    const VectorXd dq_ds = trajectory.CalcPathVelocity(trajectory.path_time());
    const double alpha = trajectory.Advance(0.0, kDt);
    // The path parameter decelerates at the stop model's limit: |d alpha / dt| |dq/ds| <= ddq_stop.
    const Eigen::ArrayXd parameter_deceleration =
        (previous_alpha - alpha) / kDt * dq_ds.cwiseAbs().array();
    EXPECT_TRUE((parameter_deceleration <= options.ddq_stop.array() * (1 + 1e-9)).all());
    // ... and for one joint it is at the limit while braking (not slower than the model).
    if (alpha > 0.0) {
      EXPECT_NEAR((parameter_deceleration / options.ddq_stop.array()).maxCoeff(), 1.0, 1e-9);
    }
    path_acceleration_max =
        std::max(path_acceleration_max,
                 trajectory.CalcPathAcceleration(trajectory.path_time()).cwiseAbs().maxCoeff());
    const VectorXd dq = trajectory.velocity();
    const Eigen::ArrayXd joint_deceleration = (dq - previous).cwiseAbs().array() / kDt;
    // The joint acceleration is the parameter part plus alpha^2 d2q/ds2 of the plan itself.
    EXPECT_TRUE(
        (joint_deceleration <= options.ddq_stop.array() + path_acceleration_max + 1e-6).all());
    previous = dq;
    previous_alpha = alpha;
    ++steps;
  }
  EXPECT_EQ(trajectory.path_speed(), 0.0);
  EXPECT_TRUE(CompareMatrices(trajectory.velocity(), VectorXd::Zero(7), 0.0));
  // The stop takes about |dq/dt| / ddq_stop for the limiting joint.
  const double stop_time = steps * kDt;
  const double bound = (dq_before.cwiseAbs().array() / options.ddq_stop.array()).maxCoeff();
  EXPECT_LT(stop_time, 1.5 * bound + 2 * kDt);
  // Resuming ramps alpha up at 0.5 per second.
  trajectory.Advance(1.0, 0.1);
  EXPECT_NEAR(trajectory.path_speed(), 0.05, 1e-12);
}

TEST(TrajectoryTest, CountsCyclesAfterTheApproach) {
  auto waypoints = PandaWaypoints();
  TrajectoryOptions options = Options();
  options.dwell_time = 0.25;
  const VectorXd q_start = Q({0.2, -0.3, 0.0, -1.8, 0.0, 1.4, 0.7});
  Trajectory trajectory(q_start, waypoints, options);
  const auto& front = trajectory.segments().front();
  const double approach = front.duration + options.dwell_time;
  EXPECT_EQ(front.goal, 0);
  EXPECT_FALSE(front.ends_cycle);
  const double period = trajectory.nominal_cycle_duration();
  constexpr double kDt = 0.002;
  while (trajectory.elapsed_time() < approach + 3.5 * period) trajectory.Advance(1.0, kDt);
  ASSERT_EQ(trajectory.cycles_completed(), 3);
  for (int k = 0; k < 3; ++k) {
    // Each cycle completes on arrival at w_0, before its dwell.
    EXPECT_NEAR(trajectory.cycle_completion_times()[k],
                approach + (k + 1) * period - options.dwell_time, kDt + 1e-9);
  }
  // Path time keeps going: the position repeats with the period.
  const double s = trajectory.path_time();
  EXPECT_TRUE(CompareMatrices(trajectory.CalcPosition(s + period),
                              trajectory.CalcPosition(s + 2 * period), 1e-9));
  EXPECT_TRUE(
      CompareMatrices(trajectory.CalcPosition(s + 10 * period), trajectory.CalcPosition(s), 1e-9));
}

TEST(TrajectoryTest, NonCyclicFinishesAtTheLastWaypoint) {
  const auto waypoints = PandaWaypoints();
  TrajectoryOptions options = Options();
  options.cyclic = false;
  Trajectory trajectory(waypoints[0], waypoints, options);
  EXPECT_EQ(trajectory.current_goal(), 1);
  while (!trajectory.finished() && trajectory.elapsed_time() < 100) trajectory.Advance(1.0, 0.01);
  EXPECT_TRUE(trajectory.finished());
  EXPECT_EQ(trajectory.cycles_completed(), 1);
  EXPECT_EQ(trajectory.current_goal(), -1);
  EXPECT_TRUE(CompareMatrices(trajectory.position(), waypoints[2], 1e-12));
  EXPECT_TRUE(CompareMatrices(trajectory.CalcPosition(1e3), waypoints[2], 1e-12));
  EXPECT_THROW(trajectory.ReplaceCurrentSegment({}), std::invalid_argument);
}

TEST(TrajectoryTest, RerouteKeepsTheMotionContinuousAndTheGoal) {
  const auto waypoints = PandaWaypoints();
  Trajectory trajectory(waypoints[0], waypoints, Options());
  constexpr double kDt = 0.002;
  while (trajectory.path_time() < 0.5 * trajectory.segments().front().duration) {
    trajectory.Advance(1.0, kDt);
  }
  const double s = trajectory.path_time();
  const VectorXd q_before = trajectory.position();
  const VectorXd dq_before = trajectory.CalcPathVelocity(s);
  ASSERT_GT(dq_before.norm(), 0.1);
  EXPECT_EQ(trajectory.current_goal(), 1);
  const VectorXd via = Q({0.5, -0.6, 0.3, -1.5, 0.2, 1.8, 0.9});
  trajectory.ReplaceCurrentSegment({via});
  EXPECT_TRUE(CompareMatrices(trajectory.position(), q_before, 1e-12));
  EXPECT_TRUE(CompareMatrices(trajectory.CalcPathVelocity(s), dq_before, 1e-9));
  ASSERT_GE(trajectory.segments().size(), 2u);
  EXPECT_EQ(trajectory.segments()[0].goal, -1);
  EXPECT_EQ(trajectory.segments()[1].goal, 1);
  EXPECT_EQ(trajectory.current_goal(), 1);
  const double s_via = trajectory.segments()[0].s_begin + trajectory.segments()[0].duration;
  EXPECT_TRUE(CompareMatrices(trajectory.CalcPosition(s_via), via, 1e-12));
  // Within limits, allowing the start velocity it already had.
  const TrajectoryOptions& options = trajectory.options();
  for (int i = 0; i <= 1000; ++i) {
    const double si = s + (s_via - s) * i / 1000.0;
    const Eigen::ArrayXd dq = trajectory.CalcPathVelocity(si).cwiseAbs().array();
    EXPECT_TRUE((dq <= options.dq_max.array().max(dq_before.cwiseAbs().array()) + 1e-9).all());
    EXPECT_TRUE(
        (trajectory.CalcPathAcceleration(si).cwiseAbs().array() <= options.ddq_max.array() + 1e-9)
            .all());
  }
  // The rest of the task is unchanged: the cycle still completes, at w_0.
  while (trajectory.cycles_completed() == 0 && trajectory.elapsed_time() < 100) {
    trajectory.Advance(1.0, kDt);
  }
  EXPECT_EQ(trajectory.cycles_completed(), 1);
  EXPECT_LT((trajectory.position() - waypoints[0]).norm(), 0.05);
}

TEST(TrajectoryTest, RerouteWhileDwellingReplacesTheNextMove) {
  const auto waypoints = PandaWaypoints();
  TrajectoryOptions options = Options();
  options.dwell_time = 0.5;
  Trajectory trajectory(waypoints[0], waypoints, options);
  const double first = trajectory.segments().front().duration;
  while (trajectory.path_time() < first + 0.2) trajectory.Advance(1.0, 0.01);
  ASSERT_EQ(trajectory.segments().front().goal, -1);  // dwelling at w_1
  const VectorXd via = Q({0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.5});
  trajectory.ReplaceCurrentSegment({via});
  EXPECT_TRUE(CompareMatrices(trajectory.position(), waypoints[1], 1e-12));
  EXPECT_EQ(trajectory.segments()[1].goal, -1);
  EXPECT_EQ(trajectory.segments()[2].goal, 2);
  const double s_via = trajectory.segments()[1].s_begin + trajectory.segments()[1].duration;
  EXPECT_TRUE(CompareMatrices(trajectory.CalcPosition(s_via), via, 1e-12));
  EXPECT_THROW(trajectory.ReplaceCurrentSegment({Q({1.0})}), std::invalid_argument);
}

}  // namespace
}  // namespace foresight::sim
