// The run loop's pieces (RunScenario in run.h strings them together): a RunState built once by
// the set-up, and the named steps each control step applies to it, in this order:
//
//   RunState state(scenario, options);     // everything that can fail on bad input, no output
//   StartVideo(&state);                    // after the output folder exists
//   for (; state.step < state.num_control_steps; ++state.step) {
//     Sense(&state);        // t, the true person, robot capsules and velocities, contacts
//     Predict(&state);      // every update_stride steps: a new forecast, or forecast_failed
//     Control(&state);      // ControllerInput (with a PlanPreview) -> controller->Update
//     Act(&state);          // reroute, Trajectory::Advance(alpha), servo commands
//     Record(&state);       // safety metrics and one log.csv row
//     RecordVideoFrame(&state);
//     StepPhysics(&state);  // substeps: the person's mocap bones, gravity compensation, mj_step
//   }
//   RunSummary summary = Summarize(state);
//
// Each piece reads what the pieces before it wrote into the state and nothing else, so a test
// can run a piece alone on a prepared state. Frames: W, [m], [s] throughout.
#pragma once

#include <Eigen/Core>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "foresight/predictor/motion_io.h"
#include "foresight/sim/controller.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/render.h"
#include "foresight/sim/replay.h"
#include "foresight/sim/robot_plan.h"
#include "foresight/sim/run.h"
#include "foresight/sim/run_forecast.h"
#include "foresight/sim/safety_metrics.h"
#include "foresight/sim/scenario.h"
#include "foresight/sim/scene.h"
#include "foresight/sim/sensing.h"
#include "foresight/sim/trajectory.h"
#include "foresight/sim/video.h"

namespace foresight::sim {

/// The task without the person (run.h file comment): the trajectory rolled out at alpha = 1.
struct NominalTask {
  int cycles = 0;                ///< completed cycles
  std::optional<double> t_task;  ///< completion time of the last cycle [s]
  double path_time = 0.0;        ///< path time reached [s]
};
/// Rolls a copy of `trajectory` out for num_steps steps of dt at alpha = 1 (no MuJoCo).
NominalTask CalcNominalTask(Trajectory trajectory, int num_steps, double dt);

/// What Sense observed at the step's time t.
struct SensedState {
  double t = 0.0;                         ///< simulation time [s]
  HumanPose pose;                         ///< the true pose at t (the replay; a tracker's output)
  std::vector<Capsule> human;             ///< (kNumHumanParts) body-part capsules of pose
  std::vector<Capsule> robot;             ///< robot capsules from the simulated geoms
  std::vector<CapsuleVelocity> velocity;  ///< current end-point velocities [m/s]
  std::vector<CapsuleVelocity> nominal_velocity;  ///< the same at path speed 1 [m/s]
  /// nominal_velocity at the current path speed: what the robot is commanded to do, apart from
  /// what contacts do to it [m/s]
  std::vector<CapsuleVelocity> commanded_velocity;
  std::vector<ContactSample> contacts;  ///< robot-human contacts (MuJoCo, dist <= 0)
  /// What the controller observes of the person: `human` at the newest observed keyframe
  /// (Scenario::sensing), and that observation's age [s]; `human` and 0 without sensing effects.
  std::vector<Capsule> observed_human;
  double observation_age = 0.0;
};

/// The forecast in use.
struct ForecastState {
  PredictionUpdate update;         ///< valid when `have`
  bool have = false;               ///< a good forecast is in use
  bool failed = false;             ///< the last update failed (exception or non-finite output)
  std::string error;               ///< why
  int num_attempts = 0;            ///< updates attempted so far (the update index of the next)
  bool updated_this_step = false;  ///< Predict attempted an update in this step
  /// The next update, computed on a second thread while the simulation advances to it
  /// (RunOptions::prefetch_forecast). Its inputs are the recording's frames up to that
  /// update's keyframe and its own seed, so it equals what a call at that step would give.
  std::future<PredictionUpdate> next;
  int next_index = -1;     ///< the update index `next` was computed for
  int next_keyframe = -1;  ///< and its keyframe
};

/// Everything a run holds. Built by the set-up; the pieces above advance it.
struct RunState {
  /// The set-up: reads the recording, builds the scene, solves the waypoints, builds the
  /// trajectory, the controller and the forecaster (loading the GP), rolls out the nominal
  /// task, positions the person at t = 0. Writes nothing.
  /// @throws InputError for bad input (data, waypoints, camera, model)
  RunState(const Scenario& scenario, const RunOptions& options);
  ~RunState();
  RunState(const RunState&) = delete;
  RunState& operator=(const RunState&) = delete;

  // ---- Fixed for the run.
  const Scenario scenario;
  RunOptions options;  ///< a test may change the fault injection between steps
  const Motion motion;
  const HumanReplay replay;
  Scene scene;
  const RobotCapsuleModel robot_model;  ///< X_WR = Trans(robot.base_position)
  Trajectory trajectory;
  std::unique_ptr<SafetyController> controller;
  std::unique_ptr<RunForecaster> forecaster;  ///< null: no forecast
  int substeps = 1;                           ///< physics steps per control step
  double control_dt = 0.01;                   ///< [s]
  int num_control_steps = 0;
  int update_stride = 4;  ///< control steps per forecast update
  bool want_video = false;
  int num_frames = 0;                      ///< video frames to render
  std::vector<std::string> capsule_names;  ///< PandaCapsules() names
  NominalTask nominal;
  /// Per replay keyframe, the newest keyframe observed by then (Scenario::sensing: latency and
  /// dropped frames); keyframe k itself without sensing effects.
  std::vector<int> observed_keyframe;
  /// The observed skeleton's position noise (sensing.position_noise, sensing.h).
  ObservationNoise observation_noise{0.0, 0};

  // ---- The current step.
  int step = 0;
  SensedState sensed;
  ForecastState forecast;
  ControllerInput input;  ///< what Control gave the controller
  ControllerOutput out;   ///< what it answered
  double alpha = 1.0;     ///< path speed Act applied

  // ---- Accumulated.
  SafetyMetrics safety_metrics;
  std::unique_ptr<PredictionMetrics> prediction_metrics;  ///< null without a forecaster
  std::string log_csv;                                    ///< header and one row per recorded step
  int steps_done = 0;
  // Video (StartVideo).
  std::unique_ptr<OffscreenRenderer> renderer;
  std::unique_ptr<VideoEncoder> encoder;
  int frames_rendered = 0;
  int video_frames = 0;
  std::string video_error;

  // ---- Scratch.
  std::vector<double> jac;
  HumanPose scratch_pose;
  /// True human capsules at times j * kHindsightDt (lazily filled; Record's hindsight window).
  std::vector<std::vector<Capsule>> true_human_grid;
  std::vector<char> true_human_grid_ready;
  std::vector<std::vector<Capsule>> hindsight_window;
  std::vector<unsigned char> rgb;
};

/// The sampling period of the true human capsules in the hindsight window [s].
inline constexpr double kHindsightDt = 0.02;

/// Creates the renderer and starts the encoder if the run wants a video (writes video.mp4's
/// temporary file; a failing encoder is reported in state->video_error and on stderr).
void StartVideo(RunState* state);
/// t = step * control_dt; the true pose and its capsules; robot capsules, current and nominal
/// end-point velocities; robot-human contacts with their relative speed and body part.
void Sense(RunState* state);
/// At steps that are multiples of update_stride: a forecast from the newest keyframe at or
/// before t. A throw or non-finite output (and the injected faults of RunOptions) sets
/// forecast.failed and clears the forecast in use; a good update is added to the prediction
/// metrics.
void Predict(RunState* state);
/// Builds state->input from the sensed state and the forecast (PlanPreview of the trajectory,
/// the injected NaN of RunOptions::nan_robot_capsule_at_step) and calls the controller.
void Control(RunState* state);
/// Replaces the current segment with an accepted reroute, advances the trajectory by the
/// controller's alpha and commands the servos.
void Act(RunState* state);
/// Adds the step to the safety metrics (hindsight margin, contacts, collisions) and appends
/// its log.csv row.
void Record(RunState* state);
/// Renders and encodes the frame due at t (frame k at the first step with t >= k / fps).
void RecordVideoFrame(RunState* state);
/// The control period's physics substeps; counts the step as done.
void StepPhysics(RunState* state);

/// The summary of the steps so far (complete = all steps done and no error).
RunSummary Summarize(const RunState& state);

/// log.csv's header line (with its newline).
const char* RunLogHeader();

}  // namespace foresight::sim
