// One simulated run of a scenario: the work cell, the replayed person, the Panda's cyclic
// pick-and-place (IK -> joint-space trajectory advanced by the controller's alpha), the safety
// controller, and the outputs written atomically into one directory:
//   log.csv        one row per control step: t, d, closest robot link and human part, S_p,
//                  v_dir, alpha_now, alpha, state, contact, cycles, pred_age (t - t_observed of
//                  the prediction in use; empty before the first or without a predictor),
//                  pred_d_min (CalcPredictedSeparation of the current robot capsules and the
//                  predicted regions; empty without a prediction)
//   summary.json   safety.md 7 metrics, task cycles, wall time, real-time factor, MuJoCo
//                  warnings, "complete" (false if interrupted or failed mid-run), and
//                  "prediction" (PredictionSummary: latency, coverage/mpjpe/region size at 0.4,
//                  1.0, 2.0 s; only the forecaster's name with forecaster none)
// With predictor.forecaster gp the model is loaded before anything is written, and the predictor
// updates at every control step whose index is a multiple of update_period / control_period
// (ceil(steps / that) updates per run, 300 for 12 s at 25 Hz) from the newest replay keyframe at
// or before t (prediction.h, seed PredictionSeed(scenario.seed, update index)); its regions go
// into HumanOccupancy::predicted with t_observed = that keyframe's time. The reactive controller
// does not use them yet. The video (recording.regions) draws the regions at 0.4, 1.0 and 2.0 s
// in green, amber and red, except those wider than 1.5 m, and the overlay gives the latency and
// every horizon's mean region radius.
//   scenario.yaml  the resolved scenario (every default filled in)
//   video.mp4      H.264 (recording.video and not RunOptions::no_video)
#pragma once

#include <atomic>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "foresight/sim/prediction.h"
#include "foresight/sim/scenario.h"

namespace foresight::sim {

struct RunOptions {
  std::filesystem::path out_dir;    ///< created if missing
  std::filesystem::path data_root;  ///< Human3.6M root (motion_io.h ResolveDataRoot)
  bool no_video = false;            ///< skip the video even if the scenario asks for one
  bool progress = false;            ///< a progress line on stderr (about once per second)
  std::string ffmpeg = "ffmpeg";    ///< video encoder program
  /// Polled every control step; when it becomes true the run stops and writes its outputs with
  /// "complete": false (the CLI sets it from SIGINT).
  const std::atomic<bool>* stop_requested = nullptr;
};

/// Metrics and bookkeeping of one run (summary.json).
struct RunSummary {
  bool complete = false;
  std::string error;                  ///< why the run ended early (empty if it did not)
  double t_end = 0.0;                 ///< simulated time reached [s]
  double d_min = 0.0;                 ///< min separation over the run [m]
  double t_dmin = 0.0;                ///< when [s]
  std::vector<double> d_min_by_part;  ///< (kNumHumanParts) [m]
  double t_violation = 0.0;           ///< time with d < S_p (ISO, any pair) [s]
  int n_violation = 0;                ///< violation episodes
  double max_violation_depth = 0.0;   ///< max(S_p - d) [m] (<= 0: never violated)
  double violation_integral = 0.0;    ///< integral of max(0, S_p - d) dt [m s]
  int n_pstop = 0;
  double pstop_time_total = 0.0, pstop_time_max = 0.0;  ///< [s]
  double alpha_mean = 1.0;
  double time_scaled_fraction = 0.0;  ///< fraction of control steps with alpha < 1
  int n_contact = 0;                  ///< robot-human contact episodes (MuJoCo contacts)
  int n_contact_critical = 0;         ///< of those, with robot speed > contact_speed_max
  int task_cycles = 0;
  std::vector<double> cycle_times;  ///< completion time of each cycle [s]
  double run_wall_time = 0.0;       ///< [s]
  double rtf = 0.0;                 ///< simulated / wall time
  int mujoco_warnings = 0;          ///< sum of d->warning[i].number plus warning messages
  bool video_requested = false;
  bool video_written = false;
  int video_frames = 0;
  std::string video_error;
  PredictionSummary prediction;  ///< forecaster kNone: no prediction

  nlohmann::json ToJson() const;
};

/// Runs the scenario and writes the outputs. Errors before the run starts (bad data, an
/// unreachable waypoint, an unknown camera, a missing or corrupt predictor model) throw
/// InputError naming the scenario file and write nothing; an error during
/// the run writes the outputs with "complete": false and is rethrown. A video failure is reported
/// in summary.video_error and on stderr, and the logs are still written.
/// @throws InputError for bad input, std::exception for failures mid-run
RunSummary RunScenario(const Scenario& scenario, const RunOptions& options);

/// The number of video frames a run of the scenario renders: round(duration * fps).
int ExpectedVideoFrames(const Scenario& scenario);

}  // namespace foresight::sim
