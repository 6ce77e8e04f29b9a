// `foresight run SCENARIO.yaml --out DIR [--no-video] [--no-plots] [--data DIR] [--controller MODE]
// [--model FILE | --no-predictor]`: validates the scenario, runs it headless with a progress
// line, and writes video.mp4, log.csv, summary.json and the resolved scenario.yaml into DIR
// (run.h), then from them timeline.png (scripts/plot_timeline.py; not with --no-plots, skipped
// with one line without python3-matplotlib) and report.html (sim/run_report.h). Neither of the two
// fails the run: a failure is one line on stdout. --controller replaces controller.mode (none |
// reactive | constant_velocity | gp | oracle). The scenario's predictor (default: the GP of
// models/p1_6d.fsgp) is loaded before anything is written; --model replaces its model file,
// --no-predictor sets predictor.forecaster to none (which only modes none and reactive consult: the
// predictive modes bring their forecaster, run_forecast.h). Ctrl-C (SIGINT) or SIGTERM stops the
// run cleanly: the outputs are still written, with "complete": false, and the exit code is 130
// (143 for SIGTERM). A video failure
// exits with code 1 after the logs are written. The run owns DIR (run_folder.h): a DIR another
// running `foresight run` holds is refused (exit 2, naming DIR and its PID), a stale lock of a
// killed run is taken over with a warning, and a previous run's outputs are removed before
// simulating; other files in DIR are left alone. `foresight compare` runs through the same
// PrepareRun and RunPrepared (run_command.h), once per controller.
#include "run_command.h"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/sim/controller.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/run_forecast.h"
#include "foresight/sim/run_report.h"
#include "stop_signals.h"

namespace foresight::cli {

namespace {

std::atomic<bool> g_stop_requested{false};
std::atomic<int> g_stop_signal{0};

void OnStopSignal(int signal) {
  g_stop_signal = signal;
  g_stop_requested = true;
}

/// The derived outputs' notes (a skipped or failed timeline or report), told after the run's own
/// lines.
void PrintNotes(const sim::DerivedRunOutputs& derived) {
  for (const std::string& note : derived.notes) std::printf("%s\n", note.c_str());
}

void RunRunCommand(const RunCommandOptions& options) {
  const RunOutcome outcome = RunPrepared(PrepareRun(options), options);
  const sim::RunSummary& summary = outcome.summary;
  if (outcome.interrupted) std::exit(StopExitCode(outcome.stop_signal));
  if (summary.video_requested && !summary.video_written) {
    throw std::runtime_error("video: " + summary.video_error);
  }
  if (!summary.complete) throw std::runtime_error("run incomplete: " + summary.error);
}

}  // namespace

void AddSharedRunFlags(CLI::App* cmd, RunCommandOptions* options) {
  cmd->add_option("--data", options->data,
                  "Dataset root (default: $H36M_DIR, else ../shared/data/h3.6m)")
      ->check(CLI::ExistingDirectory);
  cmd->add_flag("--no-plots", options->no_plots,
                "Do not write timeline.png (scripts/plot_timeline.py, run with /usr/bin/python3 "
                "and matplotlib); report.html is written either way");
  cmd->add_flag("--quiet", options->quiet, "No progress line");
  cmd->add_option("--seed", options->seed,
                  "Overrides the scenario's seed (the predictor's samples; what a scenario draws "
                  "from its ranges)")
      ->check(CLI::NonNegativeNumber);
  auto* model = cmd->add_option("--model", options->model,
                                "Predictor model file (overrides predictor.model; default: the "
                                "scenario's, else models/p1_6d.fsgp)");
  cmd->add_flag("--no-predictor", options->no_predictor,
                "Run without the GP predictor (predictor.forecaster: none; modes none and "
                "reactive only, the predictive modes bring their forecaster)")
      ->excludes(model);
}

PreparedRun PrepareRun(const RunCommandOptions& options) {
  PreparedRun prepared;
  prepared.data_root = ResolveDataRoot(options.data);
  sim::Scenario& scenario = prepared.scenario;
  scenario = sim::ReadScenario(options.scenario, prepared.data_root);
  if (!options.model.empty()) {
    scenario.predictor.forecaster = sim::ForecasterKind::kGp;
    scenario.predictor.model = options.model;
  }
  if (options.no_predictor) scenario.predictor.forecaster = sim::ForecasterKind::kNone;
  if (options.seed >= 0) scenario.seed = static_cast<std::uint64_t>(options.seed);
  if (!options.controller.empty() &&
      !sim::StringToControllerMode(options.controller, &scenario.controller.mode)) {
    throw InputError("unknown controller '" + options.controller +
                     "' (one of none, reactive, constant_velocity, gp, oracle)");
  }
  if (scenario.controller.mode == sim::ControllerMode::kGp &&
      scenario.predictor.forecaster != sim::ForecasterKind::kGp) {
    throw InputError("controller mode gp acts on the GP forecast; drop --no-predictor");
  }
  return prepared;
}

RunOutcome RunPrepared(const PreparedRun& prepared, const RunCommandOptions& options) {
  const sim::Scenario& scenario = prepared.scenario;
  const sim::ForecastSource source = sim::SelectForecastSource(scenario);
  std::fprintf(stderr, "controller: %s\n", sim::ControllerModeToString(scenario.controller.mode));
  if (source == sim::ForecastSource::kGp) {
    // Resolved here only to say where it comes from; RunScenario loads it (and names the
    // scenario file if it is missing).
    std::fprintf(stderr, "predictor: gp, model %s\n",
                 sim::ResolveModelPath(scenario.predictor.model, scenario.source).string().c_str());
  } else {
    std::fprintf(stderr, "predictor: %s\n", sim::ForecastSourceToString(source));
  }
  sim::RunOptions run;
  run.out_dir = options.out;
  run.data_root = prepared.data_root;
  run.no_video = options.no_video;
  run.progress = !options.quiet;
  run.stop_requested = &g_stop_requested;
  sim::DerivedRunOutputs derived;
  sim::AddDerivedRunOutputs(!options.no_plots, &run, &derived);
  g_stop_requested = false;
  g_stop_signal = 0;
  RunOutcome outcome;
  sim::RunSummary& summary = outcome.summary;
  try {
    const ScopedStopSignals stop_signals(OnStopSignal);
    summary = sim::RunScenario(scenario, run);
  } catch (...) {
    PrintNotes(derived);
    throw;
  }
  std::printf("run %s: %s, %.2f s simulated in %.2f s (%.1fx real time)\n", scenario.name.c_str(),
              summary.complete ? "complete" : "INCOMPLETE", summary.t_end, summary.run_wall_time,
              summary.rtf);
  const sim::SafetySummary& safety = summary.safety;
  std::printf(
      "  d_min = %.3f m at t = %.2f s, violations %d (%.2f s: %.2f s moving, %.2f s stopped), "
      "unsafe %.2f s, protective stops %d, contacts %d, MuJoCo warnings %d\n",
      safety.d_min, safety.t_dmin, safety.n_violation, safety.t_violation,
      safety.t_violation_moving, safety.t_intrusion_stopped, safety.t_unsafe, safety.n_pstop,
      safety.n_contact, summary.mujoco_warnings);
  std::printf("  task cycles %d of %d nominal, slowdown %.2f, alpha mean %.2f\n",
              summary.task_cycles, summary.cycles_nominal, summary.slowdown, safety.alpha_mean);
  if (summary.forecaster != sim::ForecastSource::kNone) {
    const auto& p = summary.prediction;
    std::printf("  forecaster %s: %d updates, latency %.1f ms mean, %.1f ms max",
                sim::ForecastSourceToString(summary.forecaster), p.num_updates, p.latency_ms_mean,
                p.latency_ms_max);
    for (const auto& h : p.horizons) {
      if (h.num_updates > 0) {
        std::printf("; %.1f s: coverage %.2f, mpjpe %.3f m", h.horizon, h.coverage, h.mpjpe);
      }
    }
    std::printf("\n");
  }
  PrintNotes(derived);
  std::printf("  outputs in %s: log.csv,%s summary.json, scenario.yaml%s%s%s\n",
              options.out.c_str(),
              summary.forecaster != sim::ForecastSource::kNone ? " predictions.csv," : "",
              summary.video_written ? ", video.mp4" : "", derived.timeline ? ", timeline.png" : "",
              derived.report ? ", report.html" : "");
  std::fflush(stdout);  // before the next run's stderr lines
  outcome.timeline = derived.timeline;
  outcome.report = derived.report;
  outcome.interrupted = !summary.complete && g_stop_requested;
  outcome.stop_signal = g_stop_signal;
  return outcome;
}

void SetupRunCommand(CLI::App& app) {
  auto options = std::make_shared<RunCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "run",
      "Run a scenario headless: video.mp4, log.csv, summary.json, scenario.yaml, timeline.png, "
      "report.html in --out");
  cmd->add_option("scenario", options->scenario, "Scenario YAML file")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", options->out,
                  "Output directory (created if missing). The run owns it: a previous run's "
                  "video.mp4, log.csv, summary.json, scenario.yaml, timeline.png, report.html "
                  "(and their temporary files) "
                  "are removed before simulating, other files are left alone; a folder held by "
                  "another running 'foresight run' (lock file .foresight.lock) is refused with "
                  "exit code 2, a stale lock of a killed run is taken over with a warning")
      ->required();
  cmd->add_flag("--no-video", options->no_video, "Do not render or encode the video");
  AddSharedRunFlags(cmd, options.get());
  cmd->add_option("--controller", options->controller,
                  "Controller mode, overrides controller.mode: none (alpha = 1), reactive (ISO "
                  "SSM on the current pose), constant_velocity | gp | oracle (act on a "
                  "constant-velocity, GP or true-future forecast)")
      ->check(CLI::IsMember(
          std::vector<std::string>(std::begin(kControllerNames), std::end(kControllerNames))));
  cmd->callback([options]() { RunRunCommand(*options); });
}

}  // namespace foresight::cli
