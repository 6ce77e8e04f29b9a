// One predictive controller step (issue 9 target: under 2 ms with all candidates and every step
// of the stop windows):
//   build/bench/sim_controller_bench --benchmark_min_time=1
// The person is S11 phoning beside the table (shared_table's placement), forecast by the
// default GP model; the robot is the Panda's pick-and-place between two table points, planned
// with our own FK. "Step" is a whole SafetyController::Update in mode gp (guard, plan check of
// every candidate until one passes, refinement); "AllCandidates" forces the worst case: the plan
// check of every candidate of 4.2 plus the refinement, each over every sample of the horizon.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <vector>

#include "foresight/predictor/model_file.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/sim/controller.h"
#include "foresight/sim/plan_check.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/replay.h"
#include "foresight/sim/robot_plan.h"

namespace foresight::sim {
namespace {

const std::filesystem::path kDataRoot =
    std::filesystem::path(FORESIGHT_BENCH_SHARED_DIR) / "data/h3.6m";

struct Cell {
  RobotCapsuleModel model{Eigen::Isometry3d(Eigen::Translation3d(0.0, 0.0, 0.75))};
  Motion motion = ReadMotion(kDataRoot, SequenceId{"S11", "phoning", 1});
  HumanReplay replay;
  HumanPredictor predictor;
  Trajectory trajectory;
  PredictionUpdate forecast;
  std::vector<Capsule> current;

  static ReplayOptions Placement() {
    ReplayOptions o;
    o.position = Eigen::Vector3d(0.3, 0.85, 0.0);
    o.yaw = -1.5707963267948966;
    return o;
  }
  static Trajectory Task(const RobotCapsuleModel& model) {
    const auto q_a = SolveTcpIkOwnFk(model, Eigen::Vector3d(0.45, 0.20, 0.85), Panda().q_ready);
    const auto q_b = SolveTcpIkOwnFk(model, Eigen::Vector3d(0.45, -0.30, 0.85), *q_a);
    Trajectory t(*q_a, {*q_a, *q_b}, TrajectoryOptions::ForPanda(1.0));
    for (int i = 0; i < 30; ++i) t.Advance(1.0, 0.01);  // moving, mid-segment
    return t;
  }
  Cell()
      : replay(motion, 0, 10.0, Placement()),
        predictor(MotionPredictor(LoadPredictorModel(DefaultModelPath())),
                  [] {
                    PredictorOptions o;
                    o.root_motion = false;
                    return o;
                  }()),
        trajectory(Task(model)) {
    const int k = 50;  // 2 s into the clip
    forecast = predictor.Update(motion, 0, replay, k, 1);
    HumanPose pose;
    replay.CalcKeyframePose(k, &pose);
    current = CalcHumanCapsules(pose.p_WJ);
  }

  ControllerInput Input(const PlanPreview& plan) const {
    ControllerInput input;
    input.t = forecast.t_observed;
    input.dt = 0.01;
    plan.CalcCapsuleMotion(trajectory.path_time(), &input.robot.capsules,
                           &input.robot.nominal_velocity);
    input.robot.velocity = input.robot.nominal_velocity;  // at alpha = 1
    input.robot.max_alpha_decrease_rate = trajectory.CalcMaxSpeedScaleDecreaseRate();
    input.robot.plan = &plan;
    input.human.t_observed = forecast.t_observed;
    input.human.current = current;
    input.human.predicted = forecast.regions;
    return input;
  }
};

const Cell& TheCell() {
  static const Cell cell;
  return cell;
}

void BM_PredictiveControllerStep(benchmark::State& state) {
  const Cell& cell = TheCell();
  const PlanPreview plan(cell.trajectory, cell.model);
  const ControllerInput input = cell.Input(plan);
  ControllerOptions options;
  options.mode = ControllerMode::kGp;
  options.predictive.check_horizon = state.range(0) / 100.0;
  double alpha_pred = 0.0;
  for (auto _ : state) {
    auto controller = MakeSafetyController(options);  // fresh: the same work every step
    const ControllerOutput out = controller->Update(input);
    alpha_pred = out.alpha_pred;
    benchmark::DoNotOptimize(out);
  }
  state.counters["alpha_pred"] = alpha_pred;
}
BENCHMARK(BM_PredictiveControllerStep)
    ->Arg(8)
    ->Arg(100)
    ->ArgName("horizon_cs")
    ->Unit(benchmark::kMicrosecond);

void BM_PlanCheckAllCandidates(benchmark::State& state) {
  const Cell& cell = TheCell();
  const PlanPreview plan(cell.trajectory, cell.model);
  const ControllerInput input = cell.Input(plan);
  PlanCheckOptions options = PlanCheckOptions::From(SsmOptions{}, PredictiveOptions{});
  options.check_horizon = state.range(0) / 100.0;
  // Regions moved out of the way, so that every candidate's check runs to the last sample.
  HumanOccupancy far = input.human;
  for (Capsule& c : far.current) c.p0.x() += 5.0, c.p1.x() += 5.0;
  for (auto& step : far.predicted) {
    for (Capsule& c : step) c.p0.x() += 5.0, c.p1.x() += 5.0;
  }
  const RegionTimeline regions(far, options);
  int samples = 0;
  for (auto _ : state) {
    samples = 0;
    for (double alpha : {1.0, 0.75, 0.5, 0.3, 0.15, 0.9, 0.85, 0.8}) {
      const PlanCheckResult r = CheckRetimedPlan(plan, alpha, input.t, regions, options);
      samples += r.pass ? 1 : 0;
      benchmark::DoNotOptimize(r);
    }
  }
  state.counters["passing"] = samples;
}
BENCHMARK(BM_PlanCheckAllCandidates)
    ->Arg(8)
    ->Arg(100)
    ->ArgName("horizon_cs")
    ->Unit(benchmark::kMicrosecond);

// The worst case near the person: the real forecast, every candidate checked in full (the
// bounding capsules do not prune when the person is close).
void BM_PlanCheckAllCandidatesNearThePerson(benchmark::State& state) {
  const Cell& cell = TheCell();
  const PlanPreview plan(cell.trajectory, cell.model);
  const ControllerInput input = cell.Input(plan);
  PlanCheckOptions options = PlanCheckOptions::From(SsmOptions{}, PredictiveOptions{});
  options.check_horizon = state.range(0) / 100.0;
  const RegionTimeline regions(input.human, options);
  for (auto _ : state) {
    for (double alpha : {1.0, 0.75, 0.5, 0.3, 0.15, 0.9, 0.85, 0.8}) {
      benchmark::DoNotOptimize(CheckRetimedPlan(plan, alpha, input.t, regions, options));
    }
  }
}
BENCHMARK(BM_PlanCheckAllCandidatesNearThePerson)
    ->Arg(8)
    ->Arg(100)
    ->ArgName("horizon_cs")
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace foresight::sim
