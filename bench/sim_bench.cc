// Simulation speed (issue 5 targets): physics + replay + separation without video (>= 20x real
// time on one core) and offscreen rendering at 640x480 with shadows off (>= 25 frames/s).
//   build/sim_bench --benchmark_min_time=2
// The "rtf" counter is simulated seconds per wall second; "fps" is frames per wall second (wall
// time: llvmpipe renders on its own threads). Numbers depend on machine load.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <vector>

#include "foresight/predictor/model_file.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/sim/controller.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/render.h"
#include "foresight/sim/replay.h"
#include "foresight/sim/run.h"
#include "foresight/sim/scenario.h"
#include "foresight/sim/scene.h"
#include "foresight/sim/separation.h"

namespace foresight::sim {
namespace {

const std::filesystem::path kDataRoot =
    std::filesystem::path(FORESIGHT_BENCH_SHARED_DIR) / "data/h3.6m";

const Motion& S9Walking() {
  static const Motion motion = ReadMotion(kDataRoot, SequenceId{"S9", "walking", 1});
  return motion;
}

// One control period (0.01 s) = separation of every robot capsule against every human part,
// then 5 physics steps of 2 ms with the person's mocap bones updated from the replay each step.
void BM_PhysicsReplaySeparation(benchmark::State& state) {
  InstallMujocoHandlers();
  Scene scene;
  ReplayOptions options;
  options.position = Eigen::Vector3d(1.0, 0, 0);
  options.yaw = 3.14159;
  options.apply_root_motion = true;
  const HumanReplay replay(S9Walking(), 0, 40.0, options);
  const mjModel* m = scene.model();
  mjData* d = scene.mutable_data();
  HumanPose pose;
  std::vector<Capsule> robot(scene.index().robot_geom.size());
  double sim_time = 0, checksum = 0;
  for (auto _ : state) {
    if (d->time > 39.0) mj_resetData(m, d), scene.SetRobotState(Panda().q_ready);
    replay.CalcPose(d->time, &pose);
    const auto human = CalcHumanCapsules(pose.p_WJ);
    for (size_t i = 0; i < robot.size(); ++i) {
      const int g = scene.index().robot_geom[i];
      const Eigen::Vector3d c(d->geom_xpos + 3 * g);
      const Eigen::Vector3d z(d->geom_xmat[9 * g + 2], d->geom_xmat[9 * g + 5],
                              d->geom_xmat[9 * g + 8]);
      robot[i] = Capsule{c - m->geom_size[3 * g + 1] * z, c + m->geom_size[3 * g + 1] * z,
                         m->geom_size[3 * g]};
    }
    checksum += CalcMinSeparation(robot, human).min_separation;
    for (int k = 0; k < 5; ++k) {
      replay.CalcPose(d->time + m->opt.timestep, &pose);
      HumanReplay::ApplyToMocap(scene, pose, d);
      scene.ApplyGravityCompensation();
      mj_step(m, d);
    }
    sim_time += 5 * m->opt.timestep;
  }
  benchmark::DoNotOptimize(checksum);
  state.counters["rtf"] = benchmark::Counter(sim_time, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PhysicsReplaySeparation)->Unit(benchmark::kMicrosecond)->UseRealTime();

// Whole runs of `scenario` without video; the "rtf" counter is simulated seconds per wall second.
void RunWithoutVideo(benchmark::State& state, const Scenario& scenario, const char* out_name) {
  RunOptions options;
  options.out_dir = std::filesystem::temp_directory_path() / out_name;
  options.data_root = kDataRoot;
  options.no_video = true;
  double sim_time = 0;
  for (auto _ : state) sim_time += RunScenario(scenario, options).t_end;
  state.counters["rtf"] = benchmark::Counter(sim_time, benchmark::Counter::kIsRate);
}

// The whole run loop (IK, trajectory, the scenario's controller, metrics, log) without video,
// on smoke.yaml under a controller mode (state.range(0): 0 reactive, 1 gp, 2 oracle); the "rtf"
// counter is the real-time factor of a complete run (set-up, model loading and the outputs
// included).
void BM_RunScenarioNoVideo(benchmark::State& state) {
  constexpr ControllerMode kModes[] = {ControllerMode::kReactive, ControllerMode::kGp,
                                       ControllerMode::kOracle};
  Scenario scenario =
      ReadScenario(std::filesystem::path(FORESIGHT_SCENARIOS_DIR) / "smoke.yaml", kDataRoot);
  scenario.controller.mode = kModes[state.range(0)];
  state.SetLabel(ControllerModeToString(scenario.controller.mode));
  RunWithoutVideo(state, scenario, "foresight_sim_bench");
}
BENCHMARK(BM_RunScenarioNoVideo)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// A whole 12 s run of walking_approach.yaml under the GP controller (its own mode), without
// video: the real-time factor of the default scenario.
void BM_RunWalkingApproachGp(benchmark::State& state) {
  Scenario scenario = ReadScenario(
      std::filesystem::path(FORESIGHT_SCENARIOS_DIR) / "walking_approach.yaml", kDataRoot);
  scenario.controller.mode = ControllerMode::kGp;
  RunWithoutVideo(state, scenario, "foresight_sim_bench_walking");
}
BENCHMARK(BM_RunWalkingApproachGp)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// One prediction update of a run (25 Hz): the default model's forecast, the occupancy from 200
// samples, the constant-velocity root into W and the part regions (what summary.json's
// prediction.latency_ms times, plus the regions).
void BM_PredictionUpdate(benchmark::State& state) {
  ReplayOptions replay_options;
  replay_options.position = Eigen::Vector3d(2.2, 0, 0);
  replay_options.apply_root_motion = true;
  const HumanReplay replay(S9Walking(), 0, 20.0, replay_options);
  const HumanPredictor predictor(MotionPredictor(LoadPredictorModel(DefaultModelPath())),
                                 PredictorOptions{});
  int k = 0, update = 0;
  for (auto _ : state) {
    k = (k + 1) % replay.num_keyframes();
    benchmark::DoNotOptimize(predictor.Update(S9Walking(), 0, replay, k, update++));
  }
}
BENCHMARK(BM_PredictionUpdate)->Unit(benchmark::kMillisecond)->UseRealTime();

// One 640x480 frame from the overview camera (state.range(0): shadows on/off).
void BM_Render640x480(benchmark::State& state) {
  InstallMujocoHandlers();
  Scene scene;
  RenderOptions options;
  options.shadows = state.range(0) != 0;
  OffscreenRenderer renderer(scene.model(), options);
  std::vector<unsigned char> rgb;
  int frames = 0;
  for (auto _ : state) {
    renderer.Render(scene.model(), scene.mutable_data(), {{"d", "0.5 m"}, {"alpha", "1.00"}}, &rgb);
    ++frames;
  }
  state.counters["fps"] = benchmark::Counter(frames, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Render640x480)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace foresight::sim
