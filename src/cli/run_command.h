// The body of `foresight run`, shared with `foresight compare` (which runs one scenario under
// several controllers, each into its own folder, exactly as `foresight run` would): the options
// both commands take, the scenario with the command line's overrides, and one run with its
// derived outputs (timeline.png, report.html) and its lines on stdout and stderr.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>

#include "foresight/sim/run.h"
#include "foresight/sim/scenario.h"

namespace foresight::cli {

struct RunCommandOptions {
  std::string scenario;       ///< the scenario file
  std::string out;            ///< output directory
  std::string data;           ///< dataset root flag (empty: $H36M_DIR, else the default)
  bool no_video = false;      ///< skip the video
  bool no_plots = false;      ///< skip timeline.png
  bool quiet = false;         ///< no progress line
  std::string model;          ///< overrides predictor.model (and selects the gp forecaster)
  bool no_predictor = false;  ///< predictor.forecaster = none
  std::string controller;     ///< overrides controller.mode (empty: the scenario's)
  long long seed = -1;        ///< overrides the scenario's seed when >= 0 (a sweep's seeds)
};

/// The five controller modes' names, as --controller takes them.
inline constexpr const char* kControllerNames[] = {"none", "reactive", "constant_velocity", "gp",
                                                   "oracle"};

/// Binds --data, --no-plots, --quiet, --model and --no-predictor (the flags `run` and `compare`
/// share) to options.
void AddSharedRunFlags(CLI::App* cmd, RunCommandOptions* options);

/// A scenario with the command line's overrides applied, ready to run.
struct PreparedRun {
  sim::Scenario scenario;
  std::filesystem::path data_root;
};

/// Reads options.scenario and applies --model, --no-predictor and --controller (a name of
/// kControllerNames). Writes nothing.
/// @throws InputError for a bad scenario, an unknown controller name, or the gp mode without the
/// GP forecaster
PreparedRun PrepareRun(const RunCommandOptions& options);

/// What one run came to.
struct RunOutcome {
  sim::RunSummary summary;
  bool timeline = false;     ///< timeline.png written
  bool report = false;       ///< report.html written
  bool interrupted = false;  ///< stopped by SIGINT or SIGTERM ("complete": false)
  int stop_signal = 0;       ///< the signal that stopped it (stop_signals.h)
};

/// Runs a prepared scenario into options.out as `foresight run` does (the controller and
/// predictor lines, the progress line, timeline.png and report.html, the summary lines) and
/// returns instead of exiting: an interrupted run, a video failure or an incomplete run are left
/// to the caller (RunOutcome, summary.video_error, summary.complete).
/// @throws what sim::RunScenario throws (InputError before anything is written; other errors
/// after the outputs of a run that failed mid-way are written)
RunOutcome RunPrepared(const PreparedRun& prepared, const RunCommandOptions& options);

}  // namespace foresight::cli
