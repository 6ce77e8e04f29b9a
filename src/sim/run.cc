// RunScenario (run.h): the set-up, the loop of run_loop.h, and the outputs.
#include "foresight/sim/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "foresight/predictor/file_util.h"
#include "foresight/sim/mujoco_version.h"
#include "foresight/sim/run_folder.h"
#include "foresight/sim/run_loop.h"
#include "foresight/sim/scene.h"
#include "json_util.h"

namespace foresight::sim {
namespace {

using Clock = std::chrono::steady_clock;

using internal::FiniteOrNull;
using internal::OptionalOrNull;

nlohmann::json StopEventToJson(const StopEvent& e) {
  return {{"cause", StopCauseToString(e.cause)},
          {"t_trigger", e.t_trigger},
          {"t_resume", OptionalOrNull(e.t_resume)},
          {"t_standstill", OptionalOrNull(e.t_standstill)},
          {"separation", FiniteOrNull(e.separation)},
          {"protective_separation", FiniteOrNull(e.protective_separation)},
          {"robot_speed", FiniteOrNull(e.robot_speed)},
          {"braking_distance", e.braking_distance},
          {"stop_model_exceeded", e.stop_model_exceeded},
          {"detail", e.detail}};
}

nlohmann::json RerouteAttemptToJson(const RerouteAttempt& a) {
  return {{"t", a.t},
          {"kind", a.kind},
          {"via_W", {a.via_W.x(), a.via_W.y(), a.via_W.z()}},
          {"accepted", a.accepted},
          {"outcome", a.outcome},
          {"alpha", a.alpha},
          {"t_finish", FiniteOrNull(a.t_finish)},
          {"t_finish_wait", FiniteOrNull(a.t_finish_wait)}};
}

// log.csv, predictions.csv (runs with a forecaster) and, last, summary.json: a folder with a
// summary has the rest.
void WriteOutputs(const RunState& state, const RunSummary& summary) {
  const std::filesystem::path& out_dir = state.options.out_dir;
  try {
    WriteFileAtomically(out_dir / "log.csv", state.log_csv);
    if (state.prediction_metrics != nullptr) {
      WriteFileAtomically(out_dir / "predictions.csv", state.prediction_metrics->FormatCsv());
    }
    WriteFileAtomically(out_dir / "summary.json", summary.ToJson().dump(2) + "\n");
  } catch (...) {
    // Disk full or folder gone: a video or scenario.yaml without the summary that says what
    // they are would pass for a run's, so the folder is left with none of this run's outputs.
    try {
      RemovePreviousRunOutputs(out_dir);
    } catch (...) {
    }
    throw;
  }
}

// The derived outputs are extras: failing them must neither fail the run nor hide the error
// that ended it.
void WriteDerivedOutputs(const RunOptions& options, const RunSummary& summary) noexcept {
  if (!options.after_outputs) return;
  try {
    options.after_outputs(summary);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", options.out_dir.string().c_str(), e.what());
  } catch (...) {
    std::fprintf(stderr, "%s: writing the derived outputs failed\n",
                 options.out_dir.string().c_str());
  }
}

/// The run whose outputs a MuJoCo error (which exits the process) still writes, and the lock
/// it then releases.
const RunState* g_running = nullptr;
RunFolderLock* g_lock = nullptr;

void OnMujocoFatal(const char* message) {
  if (g_running == nullptr) return;
  try {
    RunSummary summary = Summarize(*g_running);
    summary.complete = false;
    summary.error = std::string("MuJoCo error: ") + message;
    WriteOutputs(*g_running, summary);
  } catch (...) {
    // Exiting anyway; nothing more can be done.
  }
  if (g_lock != nullptr) g_lock->Release();
}

void PrintProgress(const RunState& state, Clock::time_point wall_start) {
  const double wall = std::chrono::duration<double>(Clock::now() - wall_start).count();
  const double t = state.steps_done * state.control_dt;
  char pred[64] = "";
  if (state.forecast.have) {
    std::snprintf(pred, sizeof(pred), ", %s %.0f ms",
                  ForecastSourceToString(state.forecaster->source()),
                  state.forecast.update.latency_ms);
  }
  std::fprintf(stderr, "\r[run %s] t = %.1f / %.1f s, cycles = %d%s, %.1fx real time ",
               state.scenario.name.c_str(), t, state.scenario.data.duration,
               state.trajectory.cycles_completed(), pred, t / std::max(wall, 1e-9));
  std::fflush(stderr);
}

}  // namespace

int ExpectedVideoFrames(const Scenario& scenario) {
  return static_cast<int>(std::lround(scenario.data.duration * scenario.recording.fps));
}

nlohmann::json RunSummary::ToJson() const {
  nlohmann::json j = safety.ToJson();  // every safety.md 7 field at the top level
  j["complete"] = complete;
  if (!error.empty()) j["error"] = error;
  j["t_end"] = t_end;
  j["controller_mode"] = ControllerModeToString(controller_mode);
  j["forecaster"] = ForecastSourceToString(forecaster);
  nlohmann::json stop_list = nlohmann::json::array();
  for (const StopEvent& e : stops) stop_list.push_back(StopEventToJson(e));
  j["stops"] = stop_list;
  nlohmann::json reroute_list = nlohmann::json::array();
  for (const RerouteAttempt& a : reroute_attempts) reroute_list.push_back(RerouteAttemptToJson(a));
  j["reroute_attempts"] = reroute_list;
  j["task_cycles"] = task_cycles;
  j["cycle_times"] = cycle_times;
  j["cycles_nominal"] = cycles_nominal;
  j["t_task_nominal"] = OptionalOrNull(t_task_nominal);
  j["t_task"] = OptionalOrNull(t_task);
  j["success"] = OptionalOrNull(success);
  j["path_time"] = path_time;
  j["slowdown"] = FiniteOrNull(slowdown);
  j["run_wall_time"] = run_wall_time;
  j["rtf"] = rtf;
  j["mujoco_warnings"] = mujoco_warnings;
  j["mujoco_version"] = MujocoVersion();
  j["video"] = {{"requested", video_requested},
                {"written", video_written},
                {"frames", video_frames},
                {"error", video_error}};
  nlohmann::json p = prediction.ToJson();
  if (forecaster == ForecastSource::kConstantVelocity || forecaster == ForecastSource::kOracle) {
    // PredictionSummary knows only the GP; the baselines have no model, samples or root model.
    p["forecaster"] = ForecastSourceToString(forecaster);
    for (const char* key :
         {"model", "occupancy", "samples", "sampling", "root_motion", "root_model"})
      p.erase(key);
  }
  j["prediction"] = p;
  return j;
}

RunSummary RunScenario(const Scenario& given, const RunOptions& options) {
  const auto wall_start = Clock::now();
  // The person, clip and placement this seed draws (scenario.h); scenario.yaml records them.
  const Scenario scenario = DrawScenarioVariations(given);
  InstallMujocoHandlers();
  ResetMujocoWarningMessages();
  SetMujocoContext(scenario.source.string() + " (setup)");

  // The folder is the run's from here to the end (run_folder.h): a folder another run holds is
  // refused before the set-up; the lock is released however this function ends.
  RunFolderLock lock(options.out_dir);

  // Everything that can fail on bad input fails here, before any output (the lock then removes
  // the folder again if it created it).
  RunState state(scenario, options);

  // Nothing of a previous run stays beside this run's outputs; other files are left alone. Said
  // on stderr for the files this run does not replace (a video, a killed writer's temp files).
  const bool writes_video = scenario.recording.video && !options.no_video;
  std::string not_replaced;
  for (const std::string& name : RemovePreviousRunOutputs(options.out_dir)) {
    if (name == "log.csv" || name == "summary.json" || name == "scenario.yaml") continue;
    if (std::find(options.derived_outputs.begin(), options.derived_outputs.end(), name) !=
        options.derived_outputs.end()) {
      continue;
    }
    if (name == "video.mp4" && writes_video) continue;
    if (name == "predictions.csv" && state.prediction_metrics != nullptr) continue;
    not_replaced += (not_replaced.empty() ? "" : ", ") + name;
  }
  if (!not_replaced.empty()) {
    std::fprintf(stderr, "%s: removed the previous run's %s (not written by this run)\n",
                 options.out_dir.string().c_str(), not_replaced.c_str());
  }
  WriteFileAtomically(options.out_dir / "scenario.yaml", WriteScenarioYaml(scenario));
  g_running = &state;
  g_lock = &lock;
  SetMujocoFatalHook(OnMujocoFatal);
  struct HookReset {
    ~HookReset() {
      g_running = nullptr;
      g_lock = nullptr;
      SetMujocoFatalHook(nullptr);
    }
  } hook_reset;
  StartVideo(&state);

  std::string error;
  auto last_progress = Clock::now();
  try {
    for (; state.step < state.num_control_steps; ++state.step) {
      if (options.stop_requested != nullptr && options.stop_requested->load()) {
        error = "interrupted";
        break;
      }
      char context[64];
      std::snprintf(context, sizeof(context), " t=%.3f s", state.step * state.control_dt);
      SetMujocoContext(scenario.source.string() + context);
      Sense(&state);
      Predict(&state);
      Control(&state);
      Act(&state);
      Record(&state);
      RecordVideoFrame(&state);
      StepPhysics(&state);
      if (options.progress && Clock::now() - last_progress > std::chrono::seconds(1)) {
        last_progress = Clock::now();
        PrintProgress(state, wall_start);
      }
    }
  } catch (const std::exception& e) {
    RunSummary summary = Summarize(state);
    summary.complete = false;
    summary.error = e.what();
    try {
      WriteOutputs(state, summary);
      WriteDerivedOutputs(options, summary);
    } catch (const std::exception& write_error) {
      std::fprintf(stderr, "error: %s\n", write_error.what());  // the run's own error follows
    }
    throw;
  }
  if (options.progress) std::fprintf(stderr, "\n");

  bool video_written = false;
  if (state.encoder != nullptr) {
    // An interrupted run keeps the video of what it simulated.
    video_written = state.encoder->Finish(&state.video_error);
    if (!video_written) {
      std::fprintf(stderr, "error: %s (the logs are still written)\n", state.video_error.c_str());
    }
  }
  RunSummary summary = Summarize(state);
  summary.error = error;
  summary.complete = summary.complete && error.empty();
  summary.video_written = video_written;
  summary.run_wall_time = std::chrono::duration<double>(Clock::now() - wall_start).count();
  summary.rtf = summary.t_end / std::max(summary.run_wall_time, 1e-9);
  WriteOutputs(state, summary);
  WriteDerivedOutputs(options, summary);
  return summary;
}

}  // namespace foresight::sim
