// One simulated run of a scenario: the work cell, the replayed person, the Panda's cyclic
// pick-and-place (IK -> joint-space trajectory advanced by the controller's alpha), the
// forecaster of the controller mode (run_forecast.h), the safety controller (controller.h),
// and the outputs written atomically into one directory. The loop itself and its pieces
// (Sense, Predict, Control, Act, Record, StepPhysics) are in run_loop.h.
//
//   log.csv        one row per control step: t, d, closest robot link and human part, S_p,
//                  v_dir, alpha_now, alpha (applied), state, contact, cycles, pred_age
//                  (t - t_observed of the forecast in use; empty before the first, without a
//                  forecaster or after a failed update), pred_d_min (CalcPredictedSeparation of
//                  the current robot capsules and the regions in use; empty likewise),
//                  alpha_guard, alpha_pred, t_c (time to the predicted conflict [s]; empty when
//                  there is none), fallback (1 if the step used the reactive law because the
//                  forecast was stale, missing or failed), moving (1 if the robot moved: the
//                  split of t_violation into t_violation_moving and t_intrusion_stopped; by the
//                  commanded speed), obs_age (the age of the newest observation of the person the
//                  controller has, Scenario::sensing; 0 without latency or dropped frames) [s]
//   predictions.csv  with a forecaster: one row per forecast update, its time, latency and, at
//                  0.4 / 1 / 2 s, its coverage, MPJPE and mean region radius
//                  (PredictionMetrics::FormatCsv; summary.json's prediction numbers are their
//                  means)
//   summary.json   safety.md 7: every SafetySummary field (safety_metrics.h) at the top level
//                  (d_min, t_violation = t_violation_moving + t_intrusion_stopped, t_unsafe,
//                  n_unsafe, hindsight_margin_min, contact energy, collisions, stops by cause,
//                  reroutes, ...), the stop events and reroute attempts, the task numbers below,
//                  wall time, real-time factor, MuJoCo warnings, "complete" (false if
//                  interrupted or failed mid-run), and "prediction" (PredictionSummary of the
//                  forecast in use: latency, coverage / mpjpe / region size at 0.4, 1.0, 2.0 s;
//                  only the forecaster's name without one)
//   scenario.yaml  the resolved scenario (every default filled in)
//   video.mp4      H.264 (recording.video and not RunOptions::no_video)
//
// The run owns the folder (run_folder.h): it holds the folder's lock file .foresight.lock from
// before the set-up to the end (a folder another live run holds is refused with InputError), and
// once the set-up has passed it removes every output of a previous run (the five names above,
// the CLI's timeline.png and report.html, and their temporary files) before it simulates, so no
// stale file (a video from an earlier run with video) sits beside this run's summary. Every other
// file in the folder is left alone.
//
// Prediction: every update_period (a multiple of the control period; ceil(steps / stride)
// updates per run, 300 for 12 s at 25 Hz) the forecaster predicts from the newest replay
// keyframe at or before t (GP seed PredictionSeed(scenario.seed, update index)); its regions go
// into HumanOccupancy::predicted with t_observed = that keyframe's time. A forecaster that
// throws or returns a non-finite value sets HumanOccupancy::forecast_failed and clears the
// regions until the next good update; the run goes on (a predictive controller then stops,
// PREDICTION_STALE). The GP model is loaded before anything is written.
//
// Hindsight safety (safety.md 7.2) is the one place the run reads the recording's future: at
// each moving step the true human capsules at t and every 0.02 s up to t + T_r + v / a_s
// (v = max robot end-point speed) feed CalcHindsightMargin. Contacts (7.1) are MuJoCo's
// robot-human contacts with dist <= 0; v_rel = |v_robot - v_human| at the contact point (the
// robot link's point velocity, the human bone's from the replay). Static and self collisions
// come from the robot's capsules (MuJoCo generates no such contacts in the work cell).
//
// Task numbers. The nominal task is the same trajectory rolled out without the person at
// alpha = 1 for the run's duration with the run's control period (no MuJoCo):
//   cycles_nominal   its completed cycles
//   t_task_nominal   the completion time of its last cycle [s] (null if cycles_nominal = 0)
//   t_task           when the run completed cycles_nominal cycles [s] (null if it did not, or
//                    if cycles_nominal = 0)
//   success          t_task is not null (null, "not judged", if cycles_nominal = 0)
//   path_time        the path time the run reached [s] (Trajectory::path_time)
//   slowdown         t_end / path_time: the work-rate slowdown, 1 at full speed, null (+inf)
//                    if the robot never moved
//
// The video draws the forecast's regions at 0.4, 1.0 and 2.0 s in green, amber and red (not
// those wider than 0.6 m), the three regions of the controller's first conflicting stop window
// nearest the robot in magenta, and the closest robot-human pair as a thin cyan line; the
// overlay gives t, d, S_p, alpha, alpha_pred, mode and state, the fallback reason, the
// forecaster and its latency, and every horizon's mean region radius.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "foresight/sim/controller.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/run_forecast.h"
#include "foresight/sim/safety_metrics.h"
#include "foresight/sim/scenario.h"

namespace foresight::sim {

struct RunSummary;

struct RunOptions {
  std::filesystem::path out_dir;    ///< created if missing; locked for the run (run_folder.h)
  std::filesystem::path data_root;  ///< Human3.6M root (motion_io.h ResolveDataRoot)
  bool no_video = false;            ///< skip the video even if the scenario asks for one
  bool progress = false;            ///< a progress line on stderr (about once per second)
  std::string ffmpeg = "ffmpeg";    ///< video encoder program
  /// Polled every control step; when it becomes true the run stops and writes its outputs with
  /// "complete": false (the CLI sets it from SIGINT).
  const std::atomic<bool>* stop_requested = nullptr;
  /// Writes the outputs derived from log.csv and summary.json (timeline.png and report.html:
  /// AddDerivedRunOutputs, run_report.h); called once they are written, also for a run that
  /// fails mid-way, while the folder is still locked, so that another run cannot take the folder
  /// between the two. An exception from it is reported on stderr and changes nothing else.
  std::function<void(const RunSummary&)> after_outputs;
  /// The names after_outputs writes: a previous run's copies are removed like every output, but
  /// not reported as "not written by this run".
  std::vector<std::string> derived_outputs;
  // Fault injection for tests (-1: off). Indices count from 0.
  /// The forecaster throws at this update (a predictor failure).
  int fail_prediction_at_update = -1;
  /// Compute each forecast update on a second thread while the simulation advances to it
  /// (the results are the same as without; a test checks the logs are byte-identical).
  bool prefetch_forecast = true;
  /// This update's regions get a NaN radius (a non-finite forecast).
  int nan_prediction_at_update = -1;
  /// The controller's input at this control step gets a NaN robot capsule end point (the
  /// metrics keep the true capsules): the fail-safe wrapper's CONTROLLER_FAULT stop.
  int nan_robot_capsule_at_step = -1;
};

/// Metrics and bookkeeping of one run (summary.json).
struct RunSummary {
  bool complete = false;
  std::string error;   ///< why the run ended early (empty if it did not)
  double t_end = 0.0;  ///< simulated time reached [s]
  ControllerMode controller_mode = ControllerMode::kReactive;
  ForecastSource forecaster = ForecastSource::kNone;  ///< the forecast the controller saw
  SafetySummary safety;                               ///< safety.md 7 (safety_metrics.h)
  std::vector<StopEvent> stops;                       ///< every protective stop, in order
  std::vector<RerouteAttempt> reroute_attempts;       ///< every reroute attempt, in order
  // The task (run.h file comment).
  int task_cycles = 0;
  std::vector<double> cycle_times;  ///< completion time of each cycle [s]
  int cycles_nominal = 0;
  std::optional<double> t_task_nominal;  ///< [s]
  std::optional<double> t_task;          ///< [s]
  std::optional<bool> success;
  double path_time = 0.0;  ///< [s]
  double slowdown = std::numeric_limits<double>::infinity();
  // Cost and bookkeeping.
  double run_wall_time = 0.0;  ///< [s]
  double rtf = 0.0;            ///< simulated / wall time
  int mujoco_warnings = 0;     ///< sum of d->warning[i].number plus warning messages
  bool video_requested = false;
  bool video_written = false;
  int video_frames = 0;
  std::string video_error;
  PredictionSummary prediction;  ///< ForecastSource::kNone: no prediction

  nlohmann::json ToJson() const;
};

/// Runs the scenario and writes the outputs. A folder held by another live run throws InputError
/// naming the folder and that run's PID. Errors before the run starts (bad data, an
/// unreachable waypoint, an unknown camera, a missing or corrupt predictor model) throw
/// InputError naming the scenario file and change nothing in the folder (a folder the run
/// created is removed again); an error during
/// the run writes the outputs with "complete": false and is rethrown. A video failure is reported
/// in summary.video_error and on stderr, and the logs are still written.
/// @throws InputError for bad input, std::exception for failures mid-run
RunSummary RunScenario(const Scenario& scenario, const RunOptions& options);

/// The number of video frames a run of the scenario renders: round(duration * fps).
int ExpectedVideoFrames(const Scenario& scenario);

}  // namespace foresight::sim
