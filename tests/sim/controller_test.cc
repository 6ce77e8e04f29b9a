// Tests src/sim/controller.cc: the `none` and `reactive` controllers on a cell of several robot
// and human capsules, the predictive modes on the real Panda plan (our FK) with scripted
// regions (slowing for a region that will block the path, not for one beside it, the state
// machine, the guard, reroutes), the fallbacks for a stale, missing or failed forecast, and the
// fail-safe wrapper (exceptions and NaN become CONTROLLER_FAULT stops).
#include "foresight/sim/controller.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <stdexcept>

#include "foresight/sim/plan_check.h"
#include "foresight/sim/robot_plan.h"

namespace foresight::sim {
namespace {

using Eigen::Vector3d;
using ::testing::HasSubstr;

TEST(ControllerEnumTest, NamesRoundTrip) {
  for (auto mode :
       {ControllerMode::kNone, ControllerMode::kReactive, ControllerMode::kConstantVelocity,
        ControllerMode::kGp, ControllerMode::kOracle}) {
    ControllerMode back{};
    ASSERT_TRUE(StringToControllerMode(ControllerModeToString(mode), &back));
    EXPECT_EQ(back, mode);
  }
  EXPECT_STREQ(ControllerModeToString(ControllerMode::kConstantVelocity), "constant_velocity");
  EXPECT_TRUE(IsPredictiveMode(ControllerMode::kGp));
  EXPECT_FALSE(IsPredictiveMode(ControllerMode::kReactive));
  for (auto state :
       {ControllerState::kNominal, ControllerState::kScaled, ControllerState::kRerouting,
        ControllerState::kProtectiveStop, ControllerState::kHold}) {
    ControllerState back{};
    ASSERT_TRUE(StringToControllerState(ControllerStateToString(state), &back));
    EXPECT_EQ(back, state);
  }
  EXPECT_STREQ(StopCauseToString(StopCause::kControllerFault), "CONTROLLER_FAULT");
  EXPECT_STREQ(StopCauseToString(StopCause::kContact), "CONTACT");
}

TEST(ControllerOptionsTest, PredictiveOptionsNameTheField) {
  ControllerOptions options;
  std::string error;
  EXPECT_TRUE(options.IsValid(&error)) << error;
  options.predictive.check_horizon = 3.0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "PredictiveOptions::check_horizon = 3; must be in (0, 2]");
  options = ControllerOptions{};
  options.predictive.reroute_max_candidates = 4;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("reroute_max_candidates"));
}

// ---------------------------------------------------------------------------------------------
// none and reactive on a cell of three robot and three human capsules. The binding pair is the
// moving arm (robot 0) and the person's hand (human 0); robot 1 is static and nearer the hand
// (the closest pair, whose alpha would be 1), robot 2 moves away, humans 1 and 2 are farther.
struct Cell {
  std::vector<Capsule> robot{{Vector3d(0, 0, 0), Vector3d(0, 0, 1), 0.05},
                             {Vector3d(0.15, 0, 0.4), Vector3d(0.15, 0, 0.6), 0.05},
                             {Vector3d(-0.5, 0, 0), Vector3d(-0.5, 0, 1), 0.05}};
  std::vector<CapsuleVelocity> nominal{{Vector3d(1, 0, 0), Vector3d(1, 0, 0)},
                                       {Vector3d::Zero(), Vector3d::Zero()},
                                       {Vector3d(-1, 0, 0), Vector3d(-1, 0, 0)}};
  std::vector<Capsule> human{{Vector3d(1, 0, 0.5), Vector3d(1, 0, 0.5), 0.1},
                             {Vector3d(0, 3, 0.5), Vector3d(0, 3, 0.5), 0.1},
                             {Vector3d(1.3, 0, 0), Vector3d(1.3, 0, 1.2), 0.22}};
  void PlaceHand(double x) {
    human[0].p0 = human[0].p1 = Vector3d(x, 0, 0.5);
    human[2].p0 = Vector3d(x + 0.3, 0, 0);
    human[2].p1 = Vector3d(x + 0.3, 0, 1.2);
  }
};

ControllerInput MakeInput(const Cell& cell, double t, double dt, double alpha) {
  ControllerInput input;
  input.t = t;
  input.dt = dt;
  input.robot.capsules = cell.robot;
  input.robot.nominal_velocity = cell.nominal;
  for (const CapsuleVelocity& v : cell.nominal) {
    input.robot.velocity.push_back({alpha * v.v0, alpha * v.v1});
  }
  input.robot.alpha = alpha;
  input.robot.max_alpha_decrease_rate = 10.0;
  input.human.t_observed = t;
  input.human.current = cell.human;
  return input;
}

TEST(ControllerTest, NoneKeepsFullSpeedButReportsViolations) {
  ControllerOptions options;
  options.mode = ControllerMode::kNone;
  auto controller = MakeSafetyController(options);
  EXPECT_EQ(controller->mode(), ControllerMode::kNone);
  Cell cell;
  cell.PlaceHand(0.3);  // the arm's d = 0.15
  const ControllerOutput out = controller->Update(MakeInput(cell, 0.0, 0.01, 1.0));
  EXPECT_EQ(out.alpha, 1.0);
  EXPECT_EQ(out.state, ControllerState::kNominal);
  EXPECT_TRUE(out.ssm.violation);
  EXPECT_EQ(out.alpha_now, 0.0);
  EXPECT_TRUE(controller->stop_events().empty());
}

TEST(ControllerTest, RejectsInvalidOptionsAndInput) {
  ControllerOptions options;
  options.ssm.reaction_time = -1.0;
  EXPECT_THROW(MakeSafetyController(options), std::invalid_argument);
  auto controller = MakeSafetyController(ControllerOptions{});
  Cell cell;
  EXPECT_THROW(controller->Update(MakeInput(cell, 0.0, 0.0, 1.0)), std::invalid_argument);
}

TEST(ControllerTest, ReactiveScalesStopsHoldsAndResumes) {
  const ControllerOptions options;  // rule iso13855, linear law
  auto controller = MakeSafetyController(options);
  Cell cell;
  constexpr double kDt = 0.01;
  double t = 0.0;
  double alpha = 1.0;
  auto step = [&](double hand_x) {
    cell.PlaceHand(hand_x);
    const ControllerOutput out = controller->Update(MakeInput(cell, t, kDt, alpha));
    alpha = out.alpha;
    t += kDt;
    return out;
  };
  ControllerOutput out = step(3.0);
  EXPECT_EQ(out.state, ControllerState::kNominal);
  EXPECT_EQ(out.alpha, 1.0);
  // The hand comes in at 0.5 m/s to the arm's d = 0.775 (x = 0.925): the robot slows down
  // without ever violating SSM, since alpha is chosen for the separation one step later.
  double x = 3.0;
  while (x > 0.925 + 1e-9) {
    x = std::max(0.925, x - 0.5 * kDt);
    out = step(x);
    ASSERT_FALSE(out.ssm.violation) << "x = " << x;
    ASSERT_FALSE(out.stop_triggered) << "x = " << x;
  }
  for (int i = 0; i < 10; ++i) out = step(0.925);
  EXPECT_EQ(out.state, ControllerState::kScaled);
  // alpha_now of the moving arm (not of the closer static capsule): d = 0.775 less
  // (2.0 + 1.0) m/s * 0.01 s of closing, rule iso13855.
  const double expected_alpha = CalcCurrentSpeedScale(0.775 - 0.03, 1.0, options.ssm);
  EXPECT_NEAR(out.alpha_now, expected_alpha, 1e-12);
  EXPECT_NEAR(out.alpha, expected_alpha, 1e-12);
  EXPECT_GT(expected_alpha, 0.3);
  EXPECT_LT(expected_alpha, 0.6);
  EXPECT_NEAR(out.ssm.min_separation, 0.625, 1e-12);  // the static capsule is the closest
  // The hand comes within S_p(0) = 0.34 m of the arm: stop, brake at 10/s, hold.
  const double alpha_trigger = out.alpha;
  out = step(0.4);  // arm d = 0.25, static capsule d = 0.1
  EXPECT_TRUE(out.stop_triggered);
  EXPECT_EQ(out.state, ControllerState::kProtectiveStop);
  EXPECT_NEAR(out.alpha, alpha_trigger - 0.1, 1e-12);
  const double t_trigger = t - kDt;
  const int braking_steps = static_cast<int>(std::ceil(alpha_trigger / 0.1 - 1e-9));
  for (int i = 1; i < braking_steps; ++i) {
    out = step(0.4);
    EXPECT_EQ(out.state,
              i + 1 == braking_steps ? ControllerState::kHold : ControllerState::kProtectiveStop);
  }
  EXPECT_EQ(out.state, ControllerState::kHold);
  EXPECT_EQ(out.alpha, 0.0);
  ASSERT_EQ(controller->stop_events().size(), 1u);
  const StopEvent& event = controller->stop_events()[0];
  EXPECT_EQ(event.cause, StopCause::kCurrentViolation);
  EXPECT_NEAR(event.t_trigger, t_trigger, 1e-12);
  EXPECT_NEAR(event.separation, 0.1, 1e-12);
  ASSERT_TRUE(event.t_standstill.has_value());
  EXPECT_NEAR(*event.t_standstill, t_trigger + (braking_steps - 1) * kDt, 1e-9);
  EXPECT_FALSE(event.stop_model_exceeded);
  double braking_distance = 0.0;
  for (int i = 0; i < braking_steps; ++i) braking_distance += (alpha_trigger - 0.1 * i) * kDt;
  EXPECT_NEAR(event.braking_distance, braking_distance, 1e-12);
  EXPECT_NEAR(event.robot_speed, alpha_trigger, 1e-12);
  for (int i = 0; i < 50; ++i) out = step(0.4);
  EXPECT_EQ(out.state, ControllerState::kHold);
  // Far away the resume condition d >= S_p(0.3 v_nom) + 0.05 holds: released once it has held
  // for 0.3 s (30 steps), then alpha ramps up at 0.5/s.
  int steps_to_resume = 0;
  do {
    out = step(3.0);
    ++steps_to_resume;
  } while (!out.resumed && steps_to_resume < 100);
  EXPECT_EQ(steps_to_resume, 30);
  EXPECT_EQ(out.state, ControllerState::kScaled);
  EXPECT_NEAR(out.alpha, 0.005, 1e-12);
  ASSERT_TRUE(controller->stop_events()[0].t_resume.has_value());
  for (int i = 0; i < 199; ++i) out = step(3.0);
  EXPECT_NEAR(out.alpha, 1.0, 1e-9);
  EXPECT_EQ(out.state, ControllerState::kNominal);
}

TEST(ControllerTest, ReactiveStopsOnContact) {
  auto controller = MakeSafetyController(ControllerOptions{});
  Cell cell;
  cell.PlaceHand(3.0);
  ControllerInput input = MakeInput(cell, 0.0, 0.01, 1.0);
  input.robot.human_contact = true;
  const ControllerOutput out = controller->Update(input);
  EXPECT_TRUE(out.stop_triggered);
  EXPECT_EQ(controller->stop_events().back().cause, StopCause::kContact);
}

// The reactive controller on the cell, one control step at a time.
struct ReactiveRun {
  explicit ReactiveRun(const ControllerOptions& options = {})
      : controller(MakeSafetyController(options)) {}
  static constexpr double kDt = 0.01;
  std::unique_ptr<SafetyController> controller;
  Cell cell;
  double t = 0.0;
  double alpha = 1.0;
  /// One step with the hand at x; `rate` is the robot's max alpha decrease rate [1/s].
  ControllerOutput Step(double hand_x, bool contact = false, double rate = 10.0) {
    cell.PlaceHand(hand_x);
    ControllerInput input = MakeInput(cell, t, kDt, alpha);
    input.robot.human_contact = contact;
    input.robot.max_alpha_decrease_rate = rate;
    const ControllerOutput out = controller->Update(input);
    alpha = out.alpha;
    t += kDt;
    return out;
  }
  /// Steps with the hand at x until the robot holds (at most 200 steps).
  ControllerOutput StepUntilHold(double hand_x, double rate = 10.0) {
    ControllerOutput out;
    for (int i = 0; i < 200; ++i) {
      out = Step(hand_x, false, rate);
      if (out.state == ControllerState::kHold) break;
    }
    return out;
  }
};

// The stop model (safety.md 6): a stop whose braking from trigger to standstill takes longer than
// max_stop_time (0.2 s) is flagged. From alpha = 1 at 2/s the robot needs 0.5 s, at 8/s 0.125 s.
TEST(ControllerTest, BrakingLongerThanTheStopModelIsFlagged) {
  for (const double rate : {2.0, 8.0}) {
    SCOPED_TRACE(rate);
    ReactiveRun run;
    run.Step(3.0);
    ASSERT_EQ(run.alpha, 1.0);
    const double t_trigger = run.t;
    ASSERT_TRUE(run.Step(0.4, false, rate).stop_triggered);
    ASSERT_EQ(run.StepUntilHold(0.4, rate).state, ControllerState::kHold);
    ASSERT_EQ(run.controller->stop_events().size(), 1u);
    const StopEvent& event = run.controller->stop_events()[0];
    EXPECT_NEAR(event.t_trigger, t_trigger, 1e-12);
    ASSERT_TRUE(event.t_standstill.has_value());
    // alpha falls by rate * dt per step from the trigger step on: 0 after 1 / (rate dt) steps.
    const double braking_time = (1.0 / (rate * ReactiveRun::kDt) - 1.0) * ReactiveRun::kDt;
    EXPECT_NEAR(*event.t_standstill - event.t_trigger, braking_time, ReactiveRun::kDt + 1e-9);
    EXPECT_EQ(event.stop_model_exceeded, rate == 2.0);
  }
  // The limit is the option's: 0.5 s of braking within max_stop_time = 0.6 s is not flagged.
  ControllerOptions options;
  options.ssm.max_stop_time = 0.6;
  ReactiveRun run(options);
  run.Step(3.0);
  run.Step(0.4, false, 2.0);
  ASSERT_EQ(run.StepUntilHold(0.4, 2.0).state, ControllerState::kHold);
  ASSERT_EQ(run.controller->stop_events().size(), 1u);
  EXPECT_FALSE(run.controller->stop_events()[0].stop_model_exceeded);
}

// A contact while holding keeps the robot held, however clear the separation: the resume
// condition (which holds far away) must hold for resume_delay after the contact has ended.
TEST(ControllerTest, ContactBlocksTheResume) {
  ReactiveRun run;
  run.Step(3.0);
  ASSERT_TRUE(run.Step(0.4).stop_triggered);
  ASSERT_EQ(run.StepUntilHold(0.4).state, ControllerState::kHold);
  // Far away (d >= S_p(0.3 v_nom) + 0.05) but in contact, for twice the resume delay.
  for (int i = 0; i < 60; ++i) {
    const ControllerOutput out = run.Step(3.0, true);
    ASSERT_FALSE(out.resumed) << i;
    ASSERT_EQ(out.state, ControllerState::kHold) << i;
    ASSERT_EQ(out.alpha, 0.0) << i;
    EXPECT_GE(out.ssm.resume_clearance, 0.05) << i;  // the separation alone would release it
  }
  // The contact belongs to the open stop: no second event, still not released.
  ASSERT_EQ(run.controller->stop_events().size(), 1u);
  EXPECT_FALSE(run.controller->stop_events()[0].t_resume.has_value());
  // Released 0.3 s (30 steps) after the contact ended.
  const double t_contact_end = run.t;
  int steps = 0;
  ControllerOutput out;
  do {
    out = run.Step(3.0);
    ++steps;
  } while (!out.resumed && steps < 100);
  EXPECT_EQ(steps, 30);
  ASSERT_TRUE(run.controller->stop_events()[0].t_resume.has_value());
  EXPECT_NEAR(*run.controller->stop_events()[0].t_resume, t_contact_end + 29 * ReactiveRun::kDt,
              1e-9);
  // And a contact that starts while running opens a CONTACT stop.
  for (int i = 0; i < 10; ++i) run.Step(3.0);
  ASSERT_TRUE(run.Step(3.0, true).stop_triggered);
  ASSERT_EQ(run.controller->stop_events().size(), 2u);
  EXPECT_EQ(run.controller->stop_events()[1].cause, StopCause::kContact);
}

// After a resume the next violation opens a second stop of its own: the first keeps its times,
// the second brakes from the speed the robot had regained and is released in turn.
TEST(ControllerTest, SecondStopAfterResuming) {
  ReactiveRun run;
  run.Step(3.0);
  ASSERT_TRUE(run.Step(0.4).stop_triggered);
  ASSERT_EQ(run.StepUntilHold(0.4).state, ControllerState::kHold);
  ControllerOutput out;
  for (int i = 0; i < 100 && !out.resumed; ++i) out = run.Step(3.0);
  ASSERT_TRUE(out.resumed);
  ASSERT_EQ(run.controller->stop_events().size(), 1u);
  const StopEvent first = run.controller->stop_events()[0];
  ASSERT_TRUE(first.t_resume.has_value());
  // Ramp up at 0.5/s for 0.4 s, then the hand is back.
  for (int i = 0; i < 40; ++i) out = run.Step(3.0);
  EXPECT_EQ(out.state, ControllerState::kScaled);
  const double alpha_regained = run.alpha;
  EXPECT_NEAR(alpha_regained, 0.005 + 40 * 0.005, 1e-9);
  const double t_second = run.t;
  out = run.Step(0.4);
  EXPECT_TRUE(out.stop_triggered);
  EXPECT_EQ(out.state, ControllerState::kProtectiveStop);
  ASSERT_EQ(run.controller->stop_events().size(), 2u);
  const StopEvent& second = run.controller->stop_events()[1];
  EXPECT_EQ(second.cause, StopCause::kCurrentViolation);
  EXPECT_NEAR(second.t_trigger, t_second, 1e-12);
  EXPECT_GT(second.t_trigger, *first.t_resume);
  EXPECT_NEAR(second.robot_speed, alpha_regained, 1e-12);  // nominal speed 1 m/s
  EXPECT_NEAR(second.separation, 0.1, 1e-12);
  EXPECT_FALSE(second.t_resume.has_value());
  // The first event is as it was.
  const StopEvent& first_now = run.controller->stop_events()[0];
  EXPECT_EQ(first_now.t_trigger, first.t_trigger);
  EXPECT_EQ(first_now.t_standstill, first.t_standstill);
  EXPECT_EQ(first_now.t_resume, first.t_resume);
  // Braking from 0.205 at 10/s: standstill 3 steps after the trigger (0.105, 0.005, 0).
  ASSERT_EQ(run.StepUntilHold(0.4).state, ControllerState::kHold);
  ASSERT_TRUE(second.t_standstill.has_value());
  EXPECT_NEAR(*second.t_standstill, t_second + 2 * ReactiveRun::kDt, 1e-9);
  for (int i = 0; i < 100 && !(out = run.Step(3.0)).resumed; ++i) {
  }
  EXPECT_TRUE(out.resumed);
  ASSERT_EQ(run.controller->stop_events().size(), 2u);
  EXPECT_TRUE(run.controller->stop_events()[1].t_resume.has_value());
}

// ---------------------------------------------------------------------------------------------
// The fail-safe wrapper.

// A controller that throws (or returns NaN) while `fail` is set, and runs at full speed
// otherwise.
class FlakyController final : public SafetyController {
 public:
  bool fail = false;
  bool nan = false;
  ControllerOutput Update(const ControllerInput&) override {
    if (fail) throw std::runtime_error("flaky: singular matrix");
    ControllerOutput out;
    if (nan) out.alpha = std::nan("");
    return out;
  }
  ControllerState state() const override { return ControllerState::kNominal; }
  ControllerMode mode() const override { return ControllerMode::kGp; }
  const std::vector<StopEvent>& stop_events() const override { return events_; }
  const std::vector<RerouteAttempt>& reroute_attempts() const override { return reroutes_; }

 private:
  std::vector<StopEvent> events_;
  std::vector<RerouteAttempt> reroutes_;
};

TEST(FailSafeControllerTest, ExceptionsAndNanBecomeAProtectiveStopThatEndsAfterRecovery) {
  auto flaky = std::make_unique<FlakyController>();
  FlakyController* inner = flaky.get();
  const SsmOptions ssm;
  auto controller = MakeFailSafeController(std::move(flaky), ssm);
  Cell cell;
  cell.PlaceHand(3.0);
  double t = 0.0, alpha = 1.0;
  auto step = [&] {
    const ControllerOutput out = controller->Update(MakeInput(cell, t, 0.01, alpha));
    alpha = out.alpha;
    t += 0.01;
    return out;
  };
  EXPECT_EQ(step().alpha, 1.0);
  inner->fail = true;
  ControllerOutput out = step();
  EXPECT_TRUE(out.stop_triggered);
  EXPECT_EQ(out.state, ControllerState::kProtectiveStop);
  EXPECT_NEAR(out.alpha, 0.9, 1e-12);  // braking at the stop model's 10/s
  EXPECT_THAT(out.fallback_reason, HasSubstr("singular matrix"));
  ASSERT_EQ(controller->stop_events().size(), 1u);
  EXPECT_EQ(controller->stop_events()[0].cause, StopCause::kControllerFault);
  EXPECT_THAT(controller->stop_events()[0].detail, HasSubstr("singular matrix"));
  EXPECT_TRUE(std::isfinite(out.ssm.min_separation));  // the metrics still get the ISO check
  for (int i = 0; i < 20; ++i) out = step();
  EXPECT_EQ(out.state, ControllerState::kHold);
  EXPECT_EQ(out.alpha, 0.0);
  // Recovered, but held until it has answered normally for resume_delay (0.3 s).
  inner->fail = false;
  int steps = 0;
  do {
    out = step();
    ++steps;
  } while (!out.resumed && steps < 100);
  EXPECT_EQ(steps, 30);
  EXPECT_TRUE(controller->stop_events()[0].t_resume.has_value());
  // A NaN alpha is a fault too.
  inner->nan = true;
  out = step();
  EXPECT_TRUE(out.stop_triggered);
  EXPECT_THAT(out.fallback_reason, HasSubstr("non-finite alpha"));
  EXPECT_EQ(controller->stop_events().size(), 2u);
  EXPECT_TRUE(std::isfinite(out.alpha));
}

TEST(FailSafeControllerTest, NanInTheInputStopsEveryMode) {
  for (auto mode : {ControllerMode::kNone, ControllerMode::kReactive, ControllerMode::kGp}) {
    ControllerOptions options;
    options.mode = mode;
    auto controller = MakeSafetyController(options);
    Cell cell;
    cell.PlaceHand(3.0);
    ControllerInput input = MakeInput(cell, 0.0, 0.01, 1.0);
    input.robot.capsules[1].p0.x() = std::nan("");
    const ControllerOutput out = controller->Update(input);
    EXPECT_TRUE(out.stop_triggered) << ControllerModeToString(mode);
    EXPECT_LT(out.alpha, 1.0);
    ASSERT_EQ(controller->stop_events().size(), 1u);
    EXPECT_EQ(controller->stop_events()[0].cause, StopCause::kControllerFault);
    EXPECT_THAT(controller->stop_events()[0].detail, HasSubstr("non-finite"));
  }
}

// ---------------------------------------------------------------------------------------------
// The predictive modes on the Panda's real plan (our FK), with scripted regions.

const Eigen::Isometry3d kX_WR(Eigen::Translation3d(0.0, 0.0, 0.75));

// A pick-and-place between two TCP points (IK on our FK), starting at the first.
struct PandaTask {
  RobotCapsuleModel model{kX_WR};
  Trajectory trajectory;
  static Trajectory MakeTrajectory(const RobotCapsuleModel& model) {
    const auto q_a = SolveTcpIkOwnFk(model, Vector3d(0.45, 0.25, 0.85), Panda().q_ready);
    const auto q_b = SolveTcpIkOwnFk(model, Vector3d(0.45, -0.25, 0.85), *q_a);
    EXPECT_TRUE(q_a && q_b);
    std::vector<Eigen::VectorXd> waypoints = {*q_a, *q_b};
    TrajectoryOptions options = TrajectoryOptions::ForPanda(0.5);
    options.dwell_time = 0.2;
    return Trajectory(*q_a, waypoints, options);
  }
  PandaTask() : trajectory(MakeTrajectory(model)) {}
};

// The robot part of the controller input from the plan's current state.
RobotSafetyInput RobotInput(const PlanPreview& plan) {
  const Trajectory& trajectory = plan.trajectory();
  RobotSafetyInput robot;
  plan.CalcCapsuleMotion(trajectory.path_time(), &robot.capsules, &robot.nominal_velocity);
  for (const CapsuleVelocity& nominal : robot.nominal_velocity) {
    robot.velocity.push_back(
        {trajectory.path_speed() * nominal.v0, trajectory.path_speed() * nominal.v1});
  }
  robot.alpha = trajectory.path_speed();
  robot.max_alpha_decrease_rate = trajectory.CalcMaxSpeedScaleDecreaseRate();
  robot.plan = &plan;
  return robot;
}

// 14 part capsules, all far from the robot, except that `blocker` (if set) replaces the right
// hand.
std::vector<Capsule> Parts(const std::optional<Capsule>& blocker = std::nullopt) {
  std::vector<Capsule> parts(kNumHumanParts, Capsule{Vector3d(3, 3, 1), Vector3d(3, 3, 1.2), 0.1});
  if (blocker) parts[static_cast<int>(HumanPart::kRightHand)] = *blocker;
  return parts;
}

// A scripted forecast: the hand is at `where(t)` (nullopt: far away), known exactly (the
// oracle's zero-width regions plus Z_d).
using Script = std::function<std::optional<Vector3d>(double t)>;
HumanOccupancy ScriptedOccupancy(const Script& where, double t, double radius = 0.1) {
  HumanOccupancy human;
  human.t_observed = t;
  auto parts_at = [&](double time, double extra) {
    const std::optional<Vector3d> p = where(time);
    return p ? Parts(Capsule{*p, *p, radius + extra}) : Parts();
  };
  human.current = parts_at(t, 0.0);
  for (int k = 1; k <= 50; ++k) human.predicted.push_back(parts_at(t + 0.04 * k, 0.02));
  return human;
}

struct ClosedLoopResult {
  double path_time = 0.0;
  double alpha_min = 1.0;
  double t_first_slowdown = std::numeric_limits<double>::infinity();
  double min_distance_to_hand = std::numeric_limits<double>::infinity();
  /// The same over the steps where the robot moved (path speed > 0 after the step).
  double min_distance_to_hand_moving = std::numeric_limits<double>::infinity();
  std::vector<ControllerState> states;
  int cycles = 0;
  std::vector<StopEvent> stops;
  std::vector<RerouteAttempt> reroutes;
};

// Runs the controller against the plan kinematically (the trajectory follows alpha exactly).
ClosedLoopResult RunClosedLoop(ControllerOptions options, const Script& where, double duration,
                               double dt = 0.01) {
  PandaTask task;
  auto controller = MakeSafetyController(options);
  ClosedLoopResult result;
  for (int step = 0; step * dt < duration - 1e-9; ++step) {
    const double t = step * dt;
    const PlanPreview plan(task.trajectory, task.model);
    ControllerInput input;
    input.t = t;
    input.dt = dt;
    input.robot = RobotInput(plan);
    input.human = ScriptedOccupancy(where, t);
    const ControllerOutput out = controller->Update(input);
    if (out.reroute) task.trajectory.ReplaceCurrentSegment(*out.reroute);
    const double alpha = task.trajectory.Advance(out.alpha, dt);
    result.alpha_min = std::min(result.alpha_min, alpha);
    if (alpha < 1.0 && !std::isfinite(result.t_first_slowdown)) result.t_first_slowdown = t;
    result.states.push_back(out.state);
    if (const auto p = where(t)) {
      const std::vector<Capsule> hand = {Capsule{*p, *p, 0.1}};
      std::vector<Capsule> robot;
      plan.CalcCapsules(task.trajectory.path_time(), &robot);
      const double d = CalcMinSeparation(robot, hand).min_separation;
      result.min_distance_to_hand = std::min(result.min_distance_to_hand, d);
      if (alpha > 0.0) {
        result.min_distance_to_hand_moving = std::min(result.min_distance_to_hand_moving, d);
      }
    }
  }
  result.path_time = task.trajectory.path_time();
  result.cycles = task.trajectory.cycles_completed();
  result.stops = controller->stop_events();
  result.reroutes = controller->reroute_attempts();
  return result;
}

ControllerOptions Predictive(bool reroute = false, double stop_hold = 0.0) {
  ControllerOptions options;
  options.mode = ControllerMode::kOracle;
  options.predictive.reroute = reroute;
  options.predictive.stop_hold = stop_hold;
  return options;
}

// The TCP of the plan at path time s (where the nominal robot will be at time s).
Vector3d PlannedTcp(double s) {
  PandaTask task;
  return task.model.CalcTcpPosition(task.trajectory.CalcPosition(s));
}

TEST(PredictiveControllerTest, NobodyNearMeansFullSpeed) {
  const ClosedLoopResult r = RunClosedLoop(
      Predictive(), [](double) { return std::nullopt; }, 3.0);
  EXPECT_EQ(r.alpha_min, 1.0);
  EXPECT_NEAR(r.path_time, 3.0, 1e-9);
  EXPECT_TRUE(r.stops.empty());
}

// A hand that will be on the path from t = 1 s (where the nominal plan passes at 1.2 s): the
// forecast shows it coming, so the robot slows before t = 1 s and never moves into it. With
// safety.md 3.4's window (stop_hold 0) the robot may stand still where the hand then arrives:
// the person reaches a stopped robot, which SSM allows; with the window held open for 0.3 s it
// stops short of the hand. The same hand 0.75 m beside the path (on the person's side of the
// table) changes nothing.
TEST(PredictiveControllerTest, SlowsOrStopsInTimeForARegionOnThePathNotBesideIt) {
  const Vector3d on_path = PlannedTcp(1.2);
  const Script blocking = [&](double t) -> std::optional<Vector3d> {
    if (t < 1.0) return std::nullopt;
    return on_path;
  };
  for (const double hold : {0.0, 0.3}) {
    SCOPED_TRACE("stop_hold " + std::to_string(hold));
    const ClosedLoopResult r = RunClosedLoop(Predictive(false, hold), blocking, 3.0);
    EXPECT_LT(r.t_first_slowdown, 1.0);  // anticipated
    EXPECT_GT(r.min_distance_to_hand_moving, 0.0);
    if (hold > 0.0) {
      EXPECT_GT(r.min_distance_to_hand, 0.0);
    }
    EXPECT_LT(r.path_time, 1.2);  // it never got where the hand is
    ASSERT_FALSE(r.stops.empty());
    EXPECT_EQ(r.stops[0].cause, StopCause::kPredictedNoAlternative);
    // The stop names the region that caused it (Z_d 0.02 on the scripted 0.1 m hand).
    EXPECT_THAT(r.stops[0].detail, ::testing::StartsWith("right_hand region (radius 0.12 m) at +"));
    EXPECT_THAT(r.stops[0].detail, ::testing::EndsWith(" s ahead"));
  }

  const Vector3d beside = on_path + Vector3d(0.75, 0.0, 0.0);
  const ClosedLoopResult b = RunClosedLoop(
      Predictive(),
      [&](double t) -> std::optional<Vector3d> {
        if (t < 1.0) return std::nullopt;
        return beside;
      },
      3.0);
  EXPECT_EQ(b.alpha_min, 1.0);
  EXPECT_TRUE(b.stops.empty());
}

// SCALED -> PROTECTIVE_STOP -> HOLD while the hand blocks the path, released within 0.3 s of
// a clear check after it has gone (hysteresis), ramping back to NOMINAL. Every stop has the
// cause PREDICTED_NO_ALTERNATIVE (the guard never fires: the robot stops before the hand). The
// forecast shows the hand leaving at 2.5 s, so the robot may start creeping toward its place
// before then (and stop once more if it would arrive too early: the slowest candidate is 0.15).
TEST(PredictiveControllerTest, StateMachineOnAScriptedVisit) {
  const Vector3d on_path = PlannedTcp(1.2);
  const Script visit = [&](double t) -> std::optional<Vector3d> {
    if (t < 0.8 || t >= 2.5) return std::nullopt;
    return on_path;
  };
  const ClosedLoopResult r = RunClosedLoop(Predictive(), visit, 6.0);
  auto first = [&](ControllerState s) {
    return std::find(r.states.begin(), r.states.end(), s) - r.states.begin();
  };
  const auto scaled = first(ControllerState::kScaled);
  const auto stop = first(ControllerState::kProtectiveStop);
  const auto hold = first(ControllerState::kHold);
  ASSERT_LT(hold, static_cast<long>(r.states.size()));
  EXPECT_LT(scaled, stop);
  EXPECT_LT(stop, hold);
  ASSERT_GE(r.stops.size(), 1u);
  ASSERT_LE(r.stops.size(), 2u);
  for (const StopEvent& e : r.stops) {
    EXPECT_EQ(e.cause, StopCause::kPredictedNoAlternative);
    ASSERT_TRUE(e.t_resume.has_value());
    EXPECT_GE(*e.t_resume - *e.t_standstill, 0.3 - 1e-9);  // the resume delay
  }
  EXPECT_LT(*r.stops.back().t_resume, 2.5 + 0.4);
  EXPECT_EQ(r.states.back(), ControllerState::kNominal);
  EXPECT_GT(r.min_distance_to_hand_moving, 0.0);
}

// A person standing 0.4 m from the path: ISO's worst-case 2 m/s keeps the reactive robot
// almost still, while the predictive guard (v_h = 0) plus an accurate forecast lets it work.
TEST(PredictiveControllerTest, ForecastLetsTheRobotWorkBesideAStandingPerson) {
  const Vector3d near_path = PlannedTcp(0.8) + Vector3d(0.4, 0.0, 0.1);
  const Script standing = [&](double) -> std::optional<Vector3d> { return near_path; };
  ControllerOptions reactive;
  const ClosedLoopResult iso = RunClosedLoop(reactive, standing, 4.0);
  const ClosedLoopResult pred = RunClosedLoop(Predictive(), standing, 4.0);
  EXPECT_GT(pred.path_time, iso.path_time + 0.5);
  EXPECT_GT(pred.min_distance_to_hand, 0.0);
}

TEST(PredictiveControllerTest, StaleOrMissingForecastFallsBackToTheReactiveLaw) {
  PandaTask task;
  const PlanPreview plan(task.trajectory, task.model);
  const Vector3d near = PlannedTcp(0.0) + Vector3d(0.0, 0.0, 0.3);
  for (const bool missing : {false, true}) {
    auto gp = MakeSafetyController(Predictive());
    auto reactive = MakeSafetyController(ControllerOptions{});
    ControllerInput input;
    input.t = 1.0;
    input.dt = 0.01;
    input.robot = RobotInput(plan);
    input.human = ScriptedOccupancy([&](double) { return near; }, 1.0);
    if (missing) {
      input.human.predicted.clear();
    } else {
      input.human.t_observed = 1.0 - 0.2;  // 5 frames old
    }
    const ControllerOutput out = gp->Update(input);
    const ControllerOutput iso = reactive->Update(input);
    EXPECT_TRUE(out.fallback);
    EXPECT_EQ(out.fallback_reason, missing ? "missing" : "stale");
    EXPECT_EQ(out.alpha, iso.alpha);
    EXPECT_EQ(out.alpha_now, iso.alpha_now);
    // Near the person, ISO stops: never treated as "no human".
    EXPECT_TRUE(out.stop_triggered);
    ASSERT_EQ(gp->stop_events().size(), 1u);
    EXPECT_EQ(gp->stop_events()[0].cause, StopCause::kPredictionStale);
  }
}

// 3.3's "older than 2 frames" counts whole frames: an observation 2 frames and 30 ms old (a
// sensing latency of 2 frames, between updates) is used; 3 frames old is stale.
TEST(PredictiveControllerTest, StalenessCountsWholeFrames) {
  PandaTask task;
  const PlanPreview plan(task.trajectory, task.model);
  for (const auto& [age, stale] :
       {std::pair{0.0, false}, std::pair{0.079, false}, std::pair{0.08, false},
        std::pair{0.11, false}, std::pair{0.12, true}, std::pair{0.15, true}}) {
    SCOPED_TRACE("age " + std::to_string(age));
    auto gp = MakeSafetyController(Predictive());
    ControllerInput input;
    input.t = 1.0;
    input.dt = 0.01;
    input.robot = RobotInput(plan);
    input.human = ScriptedOccupancy([](double) { return std::nullopt; }, 1.0 - age);
    const ControllerOutput out = gp->Update(input);
    EXPECT_EQ(out.fallback, stale);
    EXPECT_EQ(out.fallback_reason, stale ? "stale" : "");
  }
}

TEST(PredictiveControllerTest, FailedOrNanForecastStops) {
  PandaTask task;
  const PlanPreview plan(task.trajectory, task.model);
  for (const bool nan : {false, true}) {
    auto gp = MakeSafetyController(Predictive());
    ControllerInput input;
    input.t = 0.0;
    input.dt = 0.01;
    input.robot = RobotInput(plan);
    input.human = ScriptedOccupancy([](double) { return std::nullopt; }, 0.0);
    if (nan) {
      input.human.predicted[10][3].radius = std::nan("");
    } else {
      input.human.forecast_failed = true;
      input.human.forecast_error = "Cholesky failed";
    }
    const ControllerOutput out = gp->Update(input);
    EXPECT_TRUE(out.stop_triggered);
    EXPECT_TRUE(out.fallback);
    ASSERT_EQ(gp->stop_events().size(), 1u);
    EXPECT_EQ(gp->stop_events()[0].cause, StopCause::kPredictionStale);
    EXPECT_THAT(gp->stop_events()[0].detail,
                HasSubstr(nan ? "non-finite predicted region" : "Cholesky failed"));
  }
}

TEST(PredictiveControllerTest, NeedsThePlan) {
  auto gp = MakeSafetyController(Predictive());
  Cell cell;
  ControllerInput input = MakeInput(cell, 0.0, 0.01, 1.0);
  input.human.current = Parts();
  input.human.predicted.assign(50, Parts());
  const ControllerOutput out = gp->Update(input);  // a fault, not a crash
  EXPECT_TRUE(out.stop_triggered);
  EXPECT_THAT(gp->stop_events()[0].detail, HasSubstr("needs the robot's plan"));
}

// A hand just below the straight path between the waypoints, there for good: waiting never
// ends, so the controller tries detours (at most 3 per conflict, at most one accepted per
// second, none toward the hand), accepts one, and goes on working without touching it.
TEST(PredictiveControllerTest, ReroutesAroundABlockedPath) {
  const Vector3d below = PlannedTcp(0.75) + Vector3d(0.0, 0.0, -0.02);
  const Script blocking = [&](double t) -> std::optional<Vector3d> {
    if (t < 0.3) return std::nullopt;
    return below;
  };
  const ClosedLoopResult without = RunClosedLoop(Predictive(false), blocking, 6.0);
  const ClosedLoopResult with = RunClosedLoop(Predictive(true), blocking, 6.0);
  ASSERT_FALSE(with.reroutes.empty());
  int accepted = 0;
  double last_accept = -1e9;
  for (const RerouteAttempt& a : with.reroutes) {
    EXPECT_THAT(
        std::vector<std::string>({"accepted", "ik_failed", "joint_limits", "static_obstacle",
                                  "toward_person", "conflict", "no_gain"}),
        ::testing::Contains(a.outcome));
    if (a.accepted) {
      ++accepted;
      EXPECT_GE(a.t - last_accept, 1.0 - 1e-9);
      last_accept = a.t;
      EXPECT_GE(a.alpha, 0.6);
      EXPECT_LE(a.t_finish, 0.9 * a.t_finish_wait + 1e-9);
    }
  }
  EXPECT_GE(accepted, 1);
  EXPECT_GT(with.path_time, without.path_time);
  EXPECT_GT(with.min_distance_to_hand, 0.0);
}

// How long a conflict lasts (CalcConflictClearTime): a hand on the path for a while clears when
// it leaves, not before and not much later; no hand is no conflict, a hand there for good never
// clears within the look-ahead.
TEST(PredictiveControllerTest, ConflictClearTimeIsWhenTheHandLeaves) {
  PandaTask task;
  const PlanPreview plan(task.trajectory, task.model);
  const PlanCheckOptions options = PlanCheckOptions::From(SsmOptions{}, PredictiveOptions{});
  const Vector3d on_path = PlannedTcp(0.05);
  auto clear_time = [&](double leaves) {
    const Script hand = [&](double t) -> std::optional<Vector3d> {
      if (t >= leaves) return std::nullopt;
      return on_path;
    };
    const RegionTimeline regions(ScriptedOccupancy(hand, 0.0), options);
    return CalcConflictClearTime(plan, 0.6, 0.0, regions, options, 1.0);
  };
  EXPECT_EQ(clear_time(0.0), 0.0);  // nobody: the plan passes now
  EXPECT_EQ(clear_time(10.0), std::numeric_limits<double>::infinity());
  for (const double leaves : {0.4, 0.8}) {
    const double t = clear_time(leaves);
    EXPECT_GT(t, 0.0) << leaves;
    EXPECT_LE(t, leaves + 0.04 + 1e-9) << leaves;  // the step at or after the hand leaves
    EXPECT_NEAR(std::remainder(t, 0.04), 0.0, 1e-9) << leaves;  // whole forecast steps
  }
  EXPECT_LT(clear_time(0.4), clear_time(0.8));
}

// 5's second trigger: a conflict expected to outlast reroute_clear_time is worth a detour at
// once, while the robot is still running; one that clears sooner is waited out, and a detour
// is tried only once the robot is held.
TEST(PredictiveControllerTest, ALastingConflictIsReroutedBeforeTheRobotIsHeld) {
  const Vector3d below = PlannedTcp(0.75) + Vector3d(0.0, 0.0, -0.02);
  const Script for_good = [&](double t) -> std::optional<Vector3d> {
    if (t < 0.3) return std::nullopt;
    return below;
  };
  ControllerOptions early = Predictive(true);
  early.predictive.reroute_alpha = 0.0;  // only the clear-time trigger
  const ClosedLoopResult r = RunClosedLoop(early, for_good, 6.0);
  ASSERT_FALSE(r.reroutes.empty());
  // Tried while the robot still runs (the held trigger is off here), not once it is stopped.
  const auto step = static_cast<std::size_t>(std::lround(r.reroutes.front().t / 0.01));
  ASSERT_LT(step, r.states.size());
  EXPECT_NE(r.states[step], ControllerState::kHold);
  EXPECT_NE(r.states[step], ControllerState::kProtectiveStop);
  EXPECT_LT(r.reroutes.front().t, 0.5);
  // A shorter look-ahead than the conflict's 0.5 s: not "lasting", so no early attempt.
  const Script briefly = [&](double t) -> std::optional<Vector3d> {
    if (t < 0.3 || t >= 0.8) return std::nullopt;
    return below;
  };
  ControllerOptions patient = early;
  patient.predictive.reroute_clear_time = 1.0;
  const ClosedLoopResult brief = RunClosedLoop(patient, briefly, 3.0);
  EXPECT_TRUE(brief.reroutes.empty());
  ControllerOptions impatient = early;
  impatient.predictive.reroute_clear_time = 0.08;
  EXPECT_FALSE(RunClosedLoop(impatient, briefly, 3.0).reroutes.empty());
  // The option is checked.
  PredictiveOptions bad;
  bad.reroute_clear_time = 0.0;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("reroute_clear_time"));
}

}  // namespace
}  // namespace foresight::sim
