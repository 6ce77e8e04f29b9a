// Tests src/sim/run.cc and run_loop.cc: a short run writes every output (log rows per control
// step, a complete summary, the resolved scenario, an MP4 with the expected frame count), a run
// interrupted before its first step or midway still writes its summary with "complete": false
// (and midway the beginning of the full run's log), the summary's numbers recomputed from
// log.csv and predictions.csv, the reactive controller against mode none on an approaching
// person, the seed's draws, and bad input fails before any output. With the GP predictor (the
// default model, few samples to stay fast): the pred_* log columns, the summary's "prediction"
// block, and a missing or corrupt model failing before any output. Every controller mode writes a
// complete summary; injected forecaster failures and a NaN controller input stop the robot
// (PREDICTION_STALE, CONTROLLER_FAULT) and the run goes on; the violation time splits into moving
// and stopped; the nominal task; the pieces of the loop run alone on a RunState.
#include "foresight/sim/run.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/sim/baseline_forecasters.h"
#include "foresight/sim/controller.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/run_forecast.h"
#include "foresight/sim/run_loop.h"
#include "foresight/sim/scenario.h"
#include "mujoco_fixture.h"
#include "scenario_texts.h"

namespace foresight::sim {
namespace {

using ::testing::HasSubstr;

using test_scenarios::kShortRun;

// log.csv's columns (run.h).
constexpr size_t kLogColumns = 19;

// Splits a CSV line into its fields (empty fields kept).
std::vector<std::string> Fields(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) out.push_back(field);
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

int CountLines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

// One log.csv row, the columns the tests read.
struct LogRow {
  double t = 0.0, d = 0.0, s_p = 0.0, alpha_now = 0.0, alpha = 0.0;
  std::string alpha_text;  // as written (4 decimals)
  std::string state;
  int contact = 0, cycles = 0;
};

// The rows of a log.csv (the header checked and skipped).
std::vector<LogRow> ParseLog(const std::string& log) {
  std::istringstream in(log);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line + "\n", RunLogHeader());
  std::vector<LogRow> rows;
  while (std::getline(in, line)) {
    const std::vector<std::string> f = Fields(line);
    EXPECT_EQ(f.size(), kLogColumns) << line;
    if (f.size() != kLogColumns) break;
    LogRow r;
    r.t = std::stod(f[0]);
    r.d = std::stod(f[1]);
    r.s_p = std::stod(f[4]);
    r.alpha_now = std::stod(f[6]);
    r.alpha = std::stod(f[7]);
    r.alpha_text = f[7];
    r.state = f[8];
    r.contact = std::stoi(f[9]);
    r.cycles = std::stoi(f[10]);
    rows.push_back(r);
  }
  return rows;
}

bool IsStoppedState(const std::string& state) {
  return state == "PROTECTIVE_STOP" || state == "HOLD";
}

int FfprobeFrameCount(const std::filesystem::path& path) {
  const std::string command =
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames "
      "-of csv=p=0 '" +
      path.string() + "' 2>/dev/null";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return -1;
  int frames = -1;
  if (std::fscanf(pipe, "%d", &frames) != 1) frames = -1;
  pclose(pipe);
  return frames;
}

class RunTest : public testing::MujocoTest {
 protected:
  Scenario ShortScenario(const std::string& extra_replace_from = "",
                         const std::string& extra_replace_to = "") {
    std::string text = kShortRun;
    if (!extra_replace_from.empty()) {
      text.replace(text.find(extra_replace_from), extra_replace_from.size(), extra_replace_to);
    }
    return ParseScenario(text, "short.yaml", foresight::testing::DataRoot());
  }
  RunOptions Options() {
    RunOptions options;
    options.out_dir = foresight::testing::ScratchDir() / "out";
    options.data_root = foresight::testing::DataRoot();
    return options;
  }
  /// Runs without video and returns the log.csv written.
  std::string RunLog(const Scenario& scenario, RunOptions options) {
    options.no_video = true;
    RunScenario(scenario, options);
    return ReadFile(options.out_dir / "log.csv");
  }
};

TEST_F(RunTest, ShortRunWritesAllOutputs) {
  const Scenario scenario = ShortScenario();
  const RunOptions options = Options();
  const RunSummary summary = RunScenario(scenario, options);
  EXPECT_TRUE(summary.complete) << summary.error;
  EXPECT_NEAR(summary.t_end, 0.6, 1e-9);
  EXPECT_EQ(summary.mujoco_warnings, 0);
  // One log row per control step (0.6 s / 0.01 s) plus the header.
  const std::string log = ReadFile(options.out_dir / "log.csv");
  EXPECT_EQ(CountLines(log), 61);
  EXPECT_THAT(log, HasSubstr("t,d,closest_robot_link,closest_human_part,S_p,v_dir,alpha_now,"));
  // Mode none never leaves NOMINAL and always applies alpha = 1, on every row; the rows are the
  // control steps in order.
  const std::vector<LogRow> rows = ParseLog(log);
  ASSERT_EQ(rows.size(), 60u);
  double d_min_logged = 1e9;
  for (size_t k = 0; k < rows.size(); ++k) {
    SCOPED_TRACE(k);
    EXPECT_NEAR(rows[k].t, 0.01 * static_cast<double>(k), 1e-9);
    EXPECT_EQ(rows[k].state, "NOMINAL");
    EXPECT_EQ(rows[k].alpha_text, "1.0000");
    d_min_logged = std::min(d_min_logged, rows[k].d);
  }
  EXPECT_EQ(summary.safety.alpha_mean, 1.0);
  EXPECT_EQ(summary.safety.time_scaled_fraction, 0.0);
  // The summary's d_min is the minimum of the logged d column.
  EXPECT_NEAR(summary.safety.d_min, d_min_logged, 1e-5);
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
  EXPECT_EQ(json["complete"], true);
  EXPECT_EQ(json["n_contact"], 0);
  EXPECT_NEAR(json["d_min"].get<double>(), summary.safety.d_min, 1e-12);
  // rtf is simulated over wall time; no cycle ends within 0.6 s; d_min is the smallest of the
  // body parts' minima.
  EXPECT_NEAR(json["rtf"].get<double>(),
              json["t_end"].get<double>() / json["run_wall_time"].get<double>(), 1e-9);
  EXPECT_EQ(json["task_cycles"], 0);
  EXPECT_EQ(rows.back().cycles, 0);
  EXPECT_TRUE(json["cycle_times"].empty());
  ASSERT_EQ(json["d_min_by_part"].size(), 14u);
  double d_min_parts = 1e9;
  for (const auto& [part, d] : json["d_min_by_part"].items()) {
    EXPECT_GE(d.get<double>(), summary.safety.d_min - 1e-12) << part;
    d_min_parts = std::min(d_min_parts, d.get<double>());
  }
  EXPECT_NEAR(d_min_parts, summary.safety.d_min, 1e-12);
  // The resolved scenario reads back to the same scenario.
  const Scenario again = ReadScenario(options.out_dir / "scenario.yaml");
  EXPECT_EQ(again.data.duration, scenario.data.duration);
  EXPECT_EQ(again.robot.waypoints.size(), scenario.robot.waypoints.size());
  // 0.6 s at 10 frames/s.
  EXPECT_EQ(ExpectedVideoFrames(scenario), 6);
  EXPECT_TRUE(summary.video_written) << summary.video_error;
  EXPECT_EQ(summary.video_frames, 6);
  EXPECT_EQ(FfprobeFrameCount(options.out_dir / "video.mp4"), 6);
}

TEST_F(RunTest, InterruptedRunWritesAnIncompleteSummary) {
  const Scenario scenario = ShortScenario();
  RunOptions options = Options();
  options.no_video = true;
  std::atomic<bool> stop{true};
  options.stop_requested = &stop;
  const RunSummary summary = RunScenario(scenario, options);
  EXPECT_FALSE(summary.complete);
  EXPECT_EQ(summary.t_end, 0.0);
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
  EXPECT_EQ(json["complete"], false);
  EXPECT_EQ(json["error"], "interrupted");
  EXPECT_EQ(CountLines(ReadFile(options.out_dir / "log.csv")), 1);  // the header alone
  EXPECT_FALSE(std::filesystem::exists(options.out_dir / "video.mp4"));
}

// The stop flag set while the run is going: here by MuJoCo's control callback, which mj_step
// calls in every physics substep, once the simulation has reached t = 0.3 s (as SIGINT would set
// it at some moment during a run, but at a simulated time the test knows).
std::atomic<bool> g_stop_flag{false};
void StopAtThreeTenths(const mjModel* /*m*/, mjData* d) {
  if (d->time >= 0.3 - 1e-9) g_stop_flag = true;
}

TEST_F(RunTest, RunInterruptedMidwayKeepsWhatItSimulated) {
  const Scenario scenario = ShortScenario();  // 0.6 s, 60 steps
  RunOptions options = Options();
  const std::string full = RunLog(scenario, options);
  ASSERT_EQ(CountLines(full), 61);
  g_stop_flag = false;
  options.stop_requested = &g_stop_flag;
  mjcb_control = StopAtThreeTenths;
  RunSummary summary;
  try {
    summary = RunScenario(scenario, options);  // with video: kept for the part simulated
  } catch (...) {
    mjcb_control = nullptr;
    throw;
  }
  mjcb_control = nullptr;
  ASSERT_TRUE(g_stop_flag.load());
  EXPECT_FALSE(summary.complete);
  EXPECT_EQ(summary.error, "interrupted");
  // The flag is polled before each step: the run ends within a step of t = 0.3 s.
  EXPECT_GE(summary.t_end, 0.3 - 1e-9);
  EXPECT_LE(summary.t_end, 0.31 + 1e-9);
  const std::string log = ReadFile(options.out_dir / "log.csv");
  const int rows = CountLines(log) - 1;
  EXPECT_NEAR(rows * 0.01, summary.t_end, 1e-9);
  // What was simulated is the full run's beginning, row for row.
  EXPECT_EQ(full.substr(0, log.size()), log);
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
  EXPECT_EQ(json["complete"], false);
  EXPECT_EQ(json["error"], "interrupted");
  EXPECT_NEAR(json["t_end"].get<double>(), summary.t_end, 1e-12);
  // The summary covers the rows written: d_min is theirs.
  double d_min = 1e9;
  for (const LogRow& r : ParseLog(log)) d_min = std::min(d_min, r.d);
  EXPECT_NEAR(json["d_min"].get<double>(), d_min, 1e-5);
  // The video holds the frames of the part simulated (10 frames/s: t = 0, 0.1, 0.2, 0.3).
  EXPECT_TRUE(summary.video_written) << summary.video_error;
  EXPECT_EQ(summary.video_frames, 4);
  EXPECT_EQ(FfprobeFrameCount(options.out_dir / "video.mp4"), 4);
}

TEST_F(RunTest, MissingFfmpegStillWritesTheLogs) {
  const Scenario scenario = ShortScenario();
  RunOptions options = Options();
  options.ffmpeg = "no-such-ffmpeg";
  const RunSummary summary = RunScenario(scenario, options);
  EXPECT_TRUE(summary.complete);
  EXPECT_FALSE(summary.video_written);
  EXPECT_THAT(summary.video_error, HasSubstr("no-such-ffmpeg"));
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
  EXPECT_EQ(json["video"]["written"], false);
  EXPECT_EQ(CountLines(ReadFile(options.out_dir / "log.csv")), 61);
}

TEST_F(RunTest, UnreachableWaypointFailsBeforeAnyOutput) {
  // Inside the 0.855 m reach sphere that the scenario reader checks, but at shoulder height with
  // the tool pointing down the wrist would have to be 0.86 m from the shoulder.
  const Scenario scenario = ShortScenario("[0.40, 0.00, 1.05]", "[0.84, 0.00, 1.08]");
  const RunOptions options = Options();
  EXPECT_THAT([&] { RunScenario(scenario, options); },
              ::testing::ThrowsMessage<InputError>(
                  HasSubstr("short.yaml: robot.waypoints[1] = [0.84, 0, 1.08] is not reachable")));
  EXPECT_FALSE(std::filesystem::exists(options.out_dir / "summary.json"));
}

// S9 walking toward the table from 2 m (the recording's root motion): the same run in mode
// `none` and `reactive`. Without a controller the robot keeps moving while the person is within
// S_p (and in hindsight could not have stopped in time); the reactive controller scales and stops
// it, so that it is (almost) never moving inside S_p and never unsafe in hindsight.
Scenario ApproachScenario(const Scenario& base, const char* mode) {
  Scenario scenario = base;
  ControllerMode m{};
  EXPECT_TRUE(StringToControllerMode(mode, &m));
  scenario.controller.mode = m;
  scenario.data.sequence.action = "walking";
  scenario.person.position = Eigen::Vector3d(2.0, 0.0, 0.0);
  scenario.person.apply_root_motion = true;
  scenario.data.duration = 3.0;
  scenario.predictor.forecaster = ForecasterKind::kNone;
  return scenario;
}

TEST_F(RunTest, ReactiveControllerKeepsTheRobotOutOfAnApproachingPerson) {
  RunOptions options = Options();
  options.no_video = true;
  const RunSummary none = RunScenario(ApproachScenario(ShortScenario(), "none"), options);
  const RunSummary reactive = RunScenario(ApproachScenario(ShortScenario(), "reactive"), options);
  ASSERT_TRUE(none.complete) << none.error;
  ASSERT_TRUE(reactive.complete) << reactive.error;
  // The control run: the person does come within S_p of the moving robot.
  EXPECT_EQ(none.safety.n_pstop, 0);
  EXPECT_GT(none.safety.t_violation_moving, 0.3);
  EXPECT_GT(none.safety.t_unsafe, 0.2);
  EXPECT_LT(none.safety.hindsight_margin_min, 0.0);
  // The reactive controller: less time in violation, and almost none of it moving.
  EXPECT_GE(reactive.safety.n_pstop, 1);
  EXPECT_LT(reactive.safety.alpha_mean, 1.0);
  EXPECT_LT(reactive.safety.t_violation, none.safety.t_violation);
  EXPECT_LT(reactive.safety.t_violation_moving, 0.1 * none.safety.t_violation_moving);
  EXPECT_EQ(reactive.safety.t_unsafe, 0.0);
  EXPECT_GT(reactive.safety.hindsight_margin_min, 0.0);
  EXPECT_EQ(reactive.safety.n_contact, 0);
}

// The summary's numbers recomputed from log.csv, on a reactive run where S9 walks past the front
// of the table (from (0.7, -1.5) heading +y): the robot scales down, stops, holds while the person
// is in front of it and resumes once they have gone. The log gives each step's closest pair,
// state and applied alpha.
TEST_F(RunTest, SummaryValuesFollowFromTheLog) {
  Scenario scenario = ApproachScenario(ShortScenario(), "reactive");
  scenario.person.position = Eigen::Vector3d(0.7, -1.5, 0.0);
  scenario.person.yaw = std::numbers::pi / 2;
  scenario.data.duration = 6.0;
  RunOptions options = Options();
  options.no_video = true;
  const RunSummary summary = RunScenario(scenario, options);
  ASSERT_TRUE(summary.complete) << summary.error;
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
  const std::vector<LogRow> rows = ParseLog(ReadFile(options.out_dir / "log.csv"));
  const double dt = 0.01;
  ASSERT_EQ(rows.size(), 600u);
  const double t_end = 600 * dt;
  EXPECT_NEAR(json["t_end"].get<double>(), t_end, 1e-9);

  // d_min and t_dmin: the first row with the smallest d (d is written to 1e-5).
  size_t k_min = 0;
  for (size_t k = 0; k < rows.size(); ++k) {
    if (rows[k].d < rows[k_min].d) k_min = k;
  }
  EXPECT_NEAR(json["d_min"].get<double>(), rows[k_min].d, 1e-5);
  const double t_dmin = json["t_dmin"].get<double>();
  const size_t k_dmin = static_cast<size_t>(std::lround(t_dmin / dt));
  ASSERT_LT(k_dmin, rows.size());
  EXPECT_NEAR(rows[k_dmin].t, t_dmin, 1e-9);
  EXPECT_NEAR(rows[k_dmin].d, rows[k_min].d, 1e-5);  // k_min unless two rows tie to 1e-5
  for (size_t k = 0; k < k_dmin; ++k) EXPECT_GT(rows[k].d, rows[k_dmin].d - 1e-5) << k;

  // t_violation: the time of the steps whose closest pair has d < S_p. (A step where only another
  // pair violated would add to it; in this run the closest pair is the violating one.)
  double t_closest_violates = 0.0;
  int near_ties = 0;
  for (const LogRow& r : rows) {
    t_closest_violates += r.d < r.s_p ? dt : 0.0;
    near_ties += std::abs(r.d - r.s_p) < 2e-5 ? 1 : 0;  // d and S_p are written to 1e-5
  }
  EXPECT_GT(t_closest_violates, 0.5);
  EXPECT_NEAR(json["t_violation"].get<double>(), t_closest_violates, near_ties * dt + 1e-9);
  EXPECT_NEAR(json["t_violation"].get<double>(),
              json["t_violation_moving"].get<double>() + json["t_intrusion_stopped"].get<double>(),
              1e-9);

  // The stops: one per entry into PROTECTIVE_STOP or HOLD; each trigger, standstill and resume
  // is the time of the row where the state changes; the stopped time is the stopped rows'.
  const nlohmann::json& stops = json["stops"];
  std::vector<size_t> entries;
  int stopped_rows = 0;
  for (size_t k = 0; k < rows.size(); ++k) {
    const bool stopped = IsStoppedState(rows[k].state);
    stopped_rows += stopped ? 1 : 0;
    if (stopped && (k == 0 || !IsStoppedState(rows[k - 1].state))) entries.push_back(k);
  }
  ASSERT_GE(entries.size(), 1u);
  ASSERT_LT(entries.back(), rows.size());
  EXPECT_EQ(json["n_pstop"].get<int>(), static_cast<int>(entries.size()));
  ASSERT_EQ(stops.size(), entries.size());
  int by_cause = 0;
  for (const auto& [cause, n] : json["n_pstop_by_cause"].items()) by_cause += n.get<int>();
  EXPECT_EQ(by_cause, static_cast<int>(entries.size()));
  for (size_t i = 0; i < entries.size(); ++i) {
    SCOPED_TRACE("stop " + std::to_string(i));
    size_t k = entries[i];
    EXPECT_NEAR(stops[i]["t_trigger"].get<double>(), rows[k].t, 1e-9);
    while (k < rows.size() && rows[k].state == "PROTECTIVE_STOP") ++k;
    if (k < rows.size() && rows[k].state == "HOLD") {
      EXPECT_NEAR(stops[i]["t_standstill"].get<double>(), rows[k].t, 1e-9);
      EXPECT_EQ(rows[k].alpha_text, "0.0000");
    }
    while (k < rows.size() && IsStoppedState(rows[k].state)) ++k;
    if (i == 0) {
      EXPECT_LT(k, rows.size()) << "the first stop must end in this run";
    }
    if (k < rows.size()) {
      EXPECT_NEAR(stops[i]["t_resume"].get<double>(), rows[k].t, 1e-9);
    } else {
      EXPECT_TRUE(stops[i]["t_resume"].is_null());
    }
  }
  EXPECT_NEAR(json["pstop_time_total"].get<double>(), stopped_rows * dt, 1e-9);
  EXPECT_NEAR(summary.safety.pstop_time_total, stopped_rows * dt, 1e-9);

  // alpha: its mean, and the fraction of steps below 1 (alpha is written to 1e-4).
  double alpha_sum = 0.0;
  int below_one = 0, ambiguous = 0;
  for (const LogRow& r : rows) {
    alpha_sum += r.alpha;
    if (r.alpha_text != "1.0000") {
      ++below_one;
    } else if (r.state != "NOMINAL") {
      ++ambiguous;  // written as 1.0000, < 1 unless the controller is NOMINAL
    }
  }
  EXPECT_NEAR(json["alpha_mean"].get<double>(), alpha_sum / rows.size(), 5e-5);
  EXPECT_GT(below_one, 30);
  const double fraction = json["time_scaled_fraction"].get<double>();
  EXPECT_GE(fraction, below_one / 600.0 - 1e-12);
  EXPECT_LE(fraction, (below_one + ambiguous) / 600.0 + 1e-12);
  EXPECT_EQ(json["n_interventions"].get<int>(), static_cast<int>(std::lround(fraction * 600)));
}

TEST_F(RunTest, PredictorFillsTheLogColumnsAndTheSummary) {
  const Scenario scenario = ShortScenario();
  const RunOptions options = Options();
  const RunSummary summary = RunScenario(scenario, options);
  ASSERT_TRUE(summary.complete) << summary.error;
  EXPECT_TRUE(summary.video_written) << summary.video_error;  // with the regions decorator
  const std::string log = ReadFile(options.out_dir / "log.csv");
  std::istringstream rows(log);
  std::string line;
  std::getline(rows, line);
  const std::vector<std::string> header = Fields(line);
  ASSERT_EQ(header.size(), kLogColumns);
  EXPECT_EQ(header[11], "pred_age");
  EXPECT_EQ(header[12], "pred_d_min");
  EXPECT_EQ(header[13], "alpha_guard");
  EXPECT_EQ(header[16], "fallback");
  EXPECT_EQ(header[17], "moving");
  EXPECT_EQ(header[18], "obs_age");
  double t_moving = 0.0, t_stopped = 0.0;  // [s] d < S_p while moving / stopped, from the log
  int n = 0;
  while (std::getline(rows, line)) {
    SCOPED_TRACE(line);
    const std::vector<std::string> f = Fields(line);
    ASSERT_EQ(f.size(), kLogColumns);
    const double t = std::stod(f[0]), d = std::stod(f[1]);
    // Updates every 0.04 s from the keyframe at t: the prediction in use is 0..0.03 s old.
    const double age = std::stod(f[11]);
    EXPECT_NEAR(age, std::fmod(t + 1e-9, 0.04), 1e-6);
    const double pred_d_min = std::stod(f[12]);
    EXPECT_TRUE(std::isfinite(pred_d_min));
    // The step-1 regions hold the body parts grown by at least Z_d, around a mean that the
    // slowly moving person (directions) reaches within a few centimetres in 0.08 s: the
    // predicted separation cannot exceed the current one by more than that.
    EXPECT_LT(pred_d_min, d + 0.05);
    // moving is the metrics' robot-moving flag: the timeline's split of the violation time.
    ASSERT_TRUE(f[17] == "0" || f[17] == "1");
    if (d < std::stod(f[4])) (f[17] == "1" ? t_moving : t_stopped) += 0.01;
    ++n;
  }
  EXPECT_EQ(n, 60);
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
  EXPECT_NEAR(t_moving, json["t_violation_moving"].get<double>(), 1e-9);
  EXPECT_NEAR(t_stopped, json["t_intrusion_stopped"].get<double>(), 1e-9);
  const nlohmann::json& p = json["prediction"];
  EXPECT_EQ(p["forecaster"], "gp");
  EXPECT_TRUE(std::filesystem::equivalent(p["model"].get<std::string>(), DefaultModelPath()));
  EXPECT_EQ(p["samples"], 16);
  // 0.6 s at one update per 0.04 s (t = 0, 0.04, ..., 0.56).
  EXPECT_EQ(p["num_updates"], 15);
  EXPECT_GT(p["latency_ms"]["mean"].get<double>(), 0.0);
  EXPECT_GE(p["latency_ms"]["max"].get<double>(), p["latency_ms"]["median"].get<double>());
  // 0.4 s: updates at t_observed <= 0.2 s (6); 1.0 and 2.0 s lie beyond the run.
  const nlohmann::json& h = p["horizons"]["0.4"];
  EXPECT_EQ(h["num_updates"], 6);
  EXPECT_GT(h["mpjpe"].get<double>(), 0.0);
  EXPECT_LT(h["mpjpe"].get<double>(), 0.5);
  // The summary's prediction numbers are the means of predictions.csv's rows (one per update;
  // the horizon's columns empty where it ends beyond the run), its latencies their mean, median
  // and maximum; a row's coverage is a whole number of the 17 body-part joints.
  {
    std::istringstream csv(ReadFile(options.out_dir / "predictions.csv"));
    std::string csv_line;
    std::getline(csv, csv_line);
    const std::vector<std::string> names = Fields(csv_line);
    auto column = [&](const std::string& name) {
      const auto it = std::find(names.begin(), names.end(), name);
      EXPECT_NE(it, names.end()) << name;
      return static_cast<size_t>(it - names.begin());
    };
    const size_t c_latency = column("latency_ms"), c_cov = column("coverage_0.4"),
                 c_mpjpe = column("mpjpe_0.4"), c_radius = column("radius_0.4"),
                 c_cov1 = column("coverage_1.0");
    std::vector<double> latency;
    double coverage = 0.0, mpjpe = 0.0, radius = 0.0;
    int with_horizon = 0;
    while (std::getline(csv, csv_line)) {
      const std::vector<std::string> f = Fields(csv_line);
      ASSERT_EQ(f.size(), names.size()) << csv_line;
      latency.push_back(std::stod(f[c_latency]));
      EXPECT_EQ(f[c_cov1], "") << csv_line;
      if (f[c_cov].empty()) continue;
      const double c = std::stod(f[c_cov]);
      EXPECT_NEAR(c * 17, std::round(c * 17), 1e-4) << csv_line;
      coverage += c;
      mpjpe += std::stod(f[c_mpjpe]);
      radius += std::stod(f[c_radius]);
      ++with_horizon;
    }
    ASSERT_EQ(latency.size(), 15u);
    ASSERT_EQ(with_horizon, 6);
    EXPECT_NEAR(h["coverage"].get<double>(), coverage / 6, 1e-6);
    EXPECT_NEAR(h["mpjpe"].get<double>(), mpjpe / 6, 1e-6);
    EXPECT_NEAR(h["region_radius_mean"].get<double>(), radius / 6, 1e-6);
    std::sort(latency.begin(), latency.end());
    double latency_sum = 0.0;
    for (double l : latency) latency_sum += l;
    EXPECT_NEAR(p["latency_ms"]["mean"].get<double>(), latency_sum / 15, 1e-3);
    EXPECT_NEAR(p["latency_ms"]["median"].get<double>(), latency[7], 1e-3);
    EXPECT_NEAR(p["latency_ms"]["max"].get<double>(), latency.back(), 1e-3);
  }
  // At least the smallest body radius plus Z_d.
  EXPECT_GT(h["region_radius_mean"].get<double>(), 0.06 + 0.02);
  EXPECT_EQ(p["horizons"]["1.0"]["num_updates"], 0);
  EXPECT_TRUE(p["horizons"]["2.0"]["coverage"].is_null());
  // The resolved scenario keeps the predictor section.
  const Scenario again = ReadScenario(options.out_dir / "scenario.yaml");
  EXPECT_EQ(again.predictor.samples, 16);
  EXPECT_EQ(again.predictor.forecaster, ForecasterKind::kGp);
}

// With a `vary:` section the seed draws the person's placement: the same seed gives the same
// log, another seed another placement and another log.
TEST_F(RunTest, SameSeedGivesTheSameLogAndAnotherSeedAnother) {
  Scenario scenario = ShortScenario("duration: 0.6",
                                    "duration: 0.2\nvary:\n"
                                    "  position_x: [1.0, 1.4]\n"
                                    "  yaw_deg: [160, 200]");
  scenario.seed = 1;
  RunOptions options = Options();
  const std::string first = RunLog(scenario, options);
  const Scenario drawn_first = ReadScenario(options.out_dir / "scenario.yaml");
  EXPECT_EQ(RunLog(scenario, options), first);
  scenario.seed = 2;
  const std::string second = RunLog(scenario, options);
  const Scenario drawn_second = ReadScenario(options.out_dir / "scenario.yaml");
  EXPECT_NE(second, first);
  EXPECT_NE(drawn_second.person.position.x(), drawn_first.person.position.x());
  for (const Scenario* s : {&drawn_first, &drawn_second}) {
    EXPECT_GE(s->person.position.x(), 1.0);
    EXPECT_LE(s->person.position.x(), 1.4);
  }
  // The logs differ in the separation (the d column), not only in some bookkeeping.
  const std::vector<LogRow> a = ParseLog(first), b = ParseLog(second);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_NE(a.back().d, b.back().d);
}

// The forecast computed ahead on a second thread is the one a sequential run computes.
TEST_F(RunTest, PrefetchedForecastsGiveTheSameLog) {
  Scenario scenario = ShortScenario("duration: 0.6", "duration: 0.5");
  scenario.controller.mode = ControllerMode::kGp;
  RunOptions options = Options();
  options.prefetch_forecast = false;
  const std::string sequential = RunLog(scenario, options);
  options.prefetch_forecast = true;
  EXPECT_EQ(RunLog(scenario, options), sequential);
  EXPECT_GT(std::count(sequential.begin(), sequential.end(), '\n'), 40);
}

// predictor.calibration (c_k of safety.md 3.3) reaches the regions the controller acts on: the
// constant-velocity forecast's 0.4 s regions grow by (c - 1) kappa sigma.
TEST_F(RunTest, CalibrationWidensTheRegions) {
  Scenario scenario = ShortScenario();
  scenario.controller.mode = ControllerMode::kConstantVelocity;
  RunOptions options = Options();
  options.no_video = true;
  RunScenario(scenario, options);
  auto radius = [&] {
    const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
    return json["prediction"]["horizons"]["0.4"]["region_radius_mean"].get<double>();
  };
  const double plain = radius();
  scenario.predictor.calibration = {2.0};
  RunScenario(scenario, options);
  // sigma at 0.4 s = 0.5 * 0.5 m/s^2 * 0.16 s^2 = 0.04 m on every joint: kappa sigma = 0.112 m.
  EXPECT_NEAR(radius() - plain, 2.80 * 0.04, 1e-9);
}

TEST_F(RunTest, SensingDelaysWhatThePredictorAndTheControllerSeeNotTheMetrics) {
  // Controller none: the robot moves the same either way, so the true metrics must not change.
  Scenario plain = ShortScenario();
  plain.data.duration = 1.0;
  Scenario sensed = plain;
  sensed.sensing.latency = 0.12;
  sensed.sensing.dropout = 0.3;
  RunOptions options = Options();
  const std::string log_plain = RunLog(plain, options);
  const nlohmann::json a = foresight::testing::LoadJson(options.out_dir / "summary.json");
  const std::string log_sensed = RunLog(sensed, options);
  const nlohmann::json b = foresight::testing::LoadJson(options.out_dir / "summary.json");
  for (const char* key : {"d_min", "t_violation", "t_violation_moving", "t_unsafe", "n_contact"}) {
    EXPECT_EQ(a[key], b[key]) << key;
  }
  // Older observations: more forecasts' 0.4 s horizon ends inside the run.
  EXPECT_GT(b["prediction"]["horizons"]["0.4"]["num_updates"].get<int>(),
            a["prediction"]["horizons"]["0.4"]["num_updates"].get<int>());
  // What was observed is older: the log's observation age is at least the latency once the run
  // is past it, more after a dropped frame, and the forecast in use is at least as old.
  std::istringstream rows_plain(log_plain), rows_sensed(log_sensed);
  std::string p, q;
  std::getline(rows_plain, p);
  std::getline(rows_sensed, q);
  int older = 0, steps = 0, d_differs = 0;
  while (std::getline(rows_plain, p) && std::getline(rows_sensed, q)) {
    const auto fp = Fields(p), fq = Fields(q);
    ASSERT_EQ(fq.size(), kLogColumns);
    const double t = std::stod(fq[0]), age = std::stod(fq[18]);
    EXPECT_EQ(std::stod(fp[18]), 0.0);
    if (t >= 0.12 - 1e-9) {
      ++steps;
      EXPECT_GE(age, 0.12 - 1e-9) << t;
      older += age > 0.12 + 0.04 - 1e-9 ? 1 : 0;
      EXPECT_GE(std::stod(fq[11]) + 1e-9, age - 0.04) << t;  // pred_age: the forecast's input
    } else {
      EXPECT_NEAR(age, t, 1e-9);  // the first frame is all there is
    }
    d_differs += fp[1] != fq[1] ? 1 : 0;  // the controller's own d is of the observed person
  }
  EXPECT_GT(steps, 50);
  EXPECT_GT(older, 0);  // some frame was dropped (p = 0.3 over 22 frames)
  EXPECT_GT(d_differs, 0);
  // The draws come from the seed: the same run again gives the same log.
  EXPECT_EQ(RunLog(sensed, options), log_sensed);
}

TEST_F(RunTest, WithoutForecasterThereAreNoPredictionNumbers) {
  Scenario scenario = ShortScenario();
  scenario.predictor.forecaster = ForecasterKind::kNone;
  scenario.predictor.model = "no/such/model.fsgp";  // never looked at
  RunOptions options = Options();
  options.no_video = true;
  const RunSummary summary = RunScenario(scenario, options);
  EXPECT_TRUE(summary.complete);
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
  EXPECT_EQ(json["prediction"]["forecaster"], "none");
  EXPECT_FALSE(json["prediction"].contains("num_updates"));
  EXPECT_FALSE(json["prediction"].contains("horizons"));
  std::istringstream rows(ReadFile(options.out_dir / "log.csv"));
  std::string line;
  std::getline(rows, line);
  while (std::getline(rows, line)) {
    const std::vector<std::string> f = Fields(line);
    ASSERT_EQ(f.size(), kLogColumns) << line;
    EXPECT_EQ(f[11], "");
    EXPECT_EQ(f[12], "");
  }
}

TEST_F(RunTest, MissingOrCorruptModelFailsBeforeAnyOutput) {
  Scenario scenario = ShortScenario();
  scenario.predictor.model = "no/such/model.fsgp";
  const RunOptions options = Options();
  EXPECT_THAT([&] { RunScenario(scenario, options); },
              ::testing::ThrowsMessage<InputError>(::testing::AllOf(
                  HasSubstr("short.yaml: predictor.model 'no/such/model.fsgp' not found"),
                  HasSubstr("no/such/model.fsgp"))));
  EXPECT_FALSE(std::filesystem::exists(options.out_dir));
  // A file that is not a model.
  const auto junk = foresight::testing::ScratchDir() / "junk.fsgp";
  std::ofstream(junk) << "not a model\n";
  scenario.predictor.model = junk.string();
  EXPECT_THAT([&] { RunScenario(scenario, options); },
              ::testing::ThrowsMessage<InputError>(::testing::AllOf(
                  HasSubstr("short.yaml: predictor.model: "), HasSubstr(junk.string()))));
  EXPECT_FALSE(std::filesystem::exists(options.out_dir));
}

// The keys summary.json has in every mode (safety.md 7 and the task numbers of run.h).
constexpr const char* kSummaryKeys[] = {"complete",
                                        "t_end",
                                        "controller_mode",
                                        "forecaster",
                                        "d_min",
                                        "t_dmin",
                                        "d_min_by_part",
                                        "d_p05",
                                        "t_violation",
                                        "t_violation_moving",
                                        "t_intrusion_stopped",
                                        "n_violation",
                                        "max_violation_depth",
                                        "violation_integral",
                                        "t_unsafe",
                                        "n_unsafe",
                                        "hindsight_margin_min",
                                        "n_contact",
                                        "n_contact_critical",
                                        "contact_energy_ratio_max",
                                        "contact_energy_ratio_by_part",
                                        "n_collision_static",
                                        "n_collision_self",
                                        "alpha_mean",
                                        "time_scaled_fraction",
                                        "n_interventions",
                                        "n_pstop",
                                        "pstop_time_total",
                                        "pstop_time_mean",
                                        "pstop_time_max",
                                        "n_pstop_by_cause",
                                        "pstop_time_by_cause",
                                        "n_reroute_attempted",
                                        "n_reroute_accepted",
                                        "stops",
                                        "reroute_attempts",
                                        "task_cycles",
                                        "cycle_times",
                                        "cycles_nominal",
                                        "t_task_nominal",
                                        "t_task",
                                        "success",
                                        "path_time",
                                        "slowdown",
                                        "run_wall_time",
                                        "rtf",
                                        "mujoco_warnings",
                                        "mujoco_version",
                                        "video",
                                        "prediction"};

// The stops of a summary.json with this cause.
std::vector<nlohmann::json> StopsWithCause(const nlohmann::json& summary, const char* cause) {
  std::vector<nlohmann::json> out;
  for (const nlohmann::json& stop : summary["stops"]) {
    if (stop["cause"] == cause) out.push_back(stop);
  }
  return out;
}

TEST_F(RunTest, EveryModeWritesACompleteSummary) {
  for (const char* mode : {"none", "reactive", "constant_velocity", "gp", "oracle"}) {
    SCOPED_TRACE(mode);
    // Closer to the table than the short scenario's person, so that the controllers act.
    Scenario scenario = ShortScenario("mode: none", std::string("mode: ") + mode);
    scenario.data.duration = 1.0;
    scenario.person.position = Eigen::Vector3d(0.9, 0.0, 0.0);
    RunOptions options = Options();
    options.no_video = true;
    const RunSummary summary = RunScenario(scenario, options);
    EXPECT_TRUE(summary.complete) << summary.error;
    EXPECT_EQ(summary.mujoco_warnings, 0);
    const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
    for (const char* key : kSummaryKeys) EXPECT_TRUE(json.contains(key)) << key;
    EXPECT_EQ(json["complete"], true);
    EXPECT_EQ(json["controller_mode"], mode);
    // none and reactive log the scenario's GP forecast; the predictive modes their own.
    const bool own = std::string(mode) != "none" && std::string(mode) != "reactive";
    EXPECT_EQ(json["forecaster"], own ? mode : "gp");
    EXPECT_EQ(json["prediction"]["forecaster"], own ? mode : "gp");
    EXPECT_EQ(json["prediction"]["num_updates"], 25);  // 1 s at 25 Hz
    // The ISO violation time is the moving and the stopped part.
    EXPECT_NEAR(summary.safety.t_violation,
                summary.safety.t_violation_moving + summary.safety.t_intrusion_stopped, 1e-9);
    EXPECT_NEAR(
        json["t_violation"].get<double>(),
        json["t_violation_moving"].get<double>() + json["t_intrusion_stopped"].get<double>(), 1e-9);
    EXPECT_GE(summary.cycles_nominal, summary.task_cycles);
    EXPECT_EQ(summary.safety.n_pstop, static_cast<int>(json["stops"].size()));
    EXPECT_EQ(summary.safety.n_reroute_attempted,
              static_cast<int>(json["reroute_attempts"].size()));
    EXPECT_EQ(json["n_collision_static"], 0);
    EXPECT_EQ(json["n_collision_self"], 0);
    // Every row has every column.
    const std::string log = ReadFile(options.out_dir / "log.csv");
    EXPECT_EQ(CountLines(log), 101);
    std::istringstream rows(log);
    std::string line;
    while (std::getline(rows, line)) ASSERT_EQ(Fields(line).size(), kLogColumns) << line;
  }
}

TEST_F(RunTest, BaselineModesLoadNoModel) {
  for (const char* mode : {"constant_velocity", "oracle"}) {
    SCOPED_TRACE(mode);
    Scenario scenario = ShortScenario("mode: none", std::string("mode: ") + mode);
    scenario.data.duration = 0.2;
    scenario.predictor.model = "no/such/model.fsgp";  // never looked at
    RunOptions options = Options();
    options.no_video = true;
    const RunSummary summary = RunScenario(scenario, options);
    EXPECT_TRUE(summary.complete) << summary.error;
    const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
    EXPECT_FALSE(json["prediction"].contains("model"));
    EXPECT_EQ(json["prediction"]["num_updates"], 5);
  }
}

TEST_F(RunTest, OracleRunIsPerfectlyCovered) {
  Scenario scenario = ShortScenario("mode: none", "mode: oracle");
  RunOptions options = Options();
  options.no_video = true;
  const RunSummary summary = RunScenario(scenario, options);
  ASSERT_TRUE(summary.complete) << summary.error;
  const HorizonMetrics& h = summary.prediction.horizons[0];  // 0.4 s
  EXPECT_EQ(h.num_updates, 6);
  EXPECT_EQ(h.coverage, 1.0);
  EXPECT_EQ(h.mpjpe, 0.0);
}

TEST_F(RunTest, PredictorFailureStopsTheRobotAndTheRunGoesOn) {
  // The oracle is cheap and lets the robot move here until update 5 (t = 0.2 s) fails.
  for (bool nan : {false, true}) {
    SCOPED_TRACE(nan ? "NaN regions" : "exception");
    Scenario scenario = ShortScenario("mode: none", "mode: oracle");
    scenario.data.duration = 1.0;
    RunOptions options = Options();
    options.no_video = true;
    (nan ? options.nan_prediction_at_update : options.fail_prediction_at_update) = 5;
    const RunSummary summary = RunScenario(scenario, options);
    EXPECT_TRUE(summary.complete) << summary.error;
    const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
    const auto stale = StopsWithCause(json, "PREDICTION_STALE");
    ASSERT_EQ(stale.size(), 1u) << json["stops"].dump();
    EXPECT_NEAR(stale[0]["t_trigger"].get<double>(), 0.2, 1e-9);
    EXPECT_EQ(json["n_pstop_by_cause"]["PREDICTION_STALE"], 1);
    // The failed update is not in the prediction metrics; the next ones are.
    EXPECT_EQ(json["prediction"]["num_updates"], 24);
    // The log has no forecast in the failed update's stride (t = 0.20 .. 0.23 s).
    const std::string log = ReadFile(options.out_dir / "log.csv");
    std::istringstream rows(log);
    std::string line;
    std::getline(rows, line);
    int without_forecast = 0;
    while (std::getline(rows, line)) without_forecast += Fields(line)[11].empty() ? 1 : 0;
    EXPECT_EQ(without_forecast, 4);
  }
}

TEST_F(RunTest, NanControllerInputIsAControllerFault) {
  Scenario scenario = ShortScenario("mode: none", "mode: reactive");
  scenario.data.duration = 1.0;
  scenario.predictor.forecaster = ForecasterKind::kNone;
  RunOptions options = Options();
  options.no_video = true;
  options.nan_robot_capsule_at_step = 20;
  const RunSummary summary = RunScenario(scenario, options);
  EXPECT_TRUE(summary.complete) << summary.error;
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
  const auto faults = StopsWithCause(json, "CONTROLLER_FAULT");
  ASSERT_EQ(faults.size(), 1u) << json["stops"].dump();
  EXPECT_NEAR(faults[0]["t_trigger"].get<double>(), 0.2, 1e-9);
  EXPECT_FALSE(faults[0]["detail"].get<std::string>().empty());
  // The metrics kept the true geometry: d_min is finite and the step's row logs the fault.
  EXPECT_TRUE(json["d_min"].is_number());
  EXPECT_TRUE(std::isfinite(summary.safety.d_min));
  EXPECT_LT(summary.safety.alpha_mean, 1.0);
}

TEST_F(RunTest, WithoutThePersonInTheWayTheTaskIsNominal) {
  // Mode none: the robot runs at alpha = 1, so the run is its own nominal task.
  Scenario scenario = ShortScenario();
  scenario.data.duration = 8.0;
  scenario.predictor.forecaster = ForecasterKind::kNone;
  RunOptions options = Options();
  options.no_video = true;
  const RunSummary summary = RunScenario(scenario, options);
  ASSERT_TRUE(summary.complete) << summary.error;
  ASSERT_GE(summary.cycles_nominal, 1);
  EXPECT_EQ(summary.task_cycles, summary.cycles_nominal);
  ASSERT_TRUE(summary.t_task.has_value());
  ASSERT_TRUE(summary.t_task_nominal.has_value());
  EXPECT_NEAR(*summary.t_task, *summary.t_task_nominal, 1e-9);
  EXPECT_EQ(summary.success, true);
  EXPECT_NEAR(summary.slowdown, 1.0, 1e-9);
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
  EXPECT_EQ(json["success"], true);
  EXPECT_NEAR(json["slowdown"].get<double>(), 1.0, 1e-9);
  // cycle_times against the log's cycles column (the count after the step's advance): cycle i
  // completed in the step of the first row counting i + 1 cycles, at that row's t + dt.
  const std::vector<LogRow> rows = ParseLog(ReadFile(options.out_dir / "log.csv"));
  ASSERT_EQ(rows.size(), 800u);
  const std::vector<double> cycle_times = json["cycle_times"].get<std::vector<double>>();
  ASSERT_EQ(static_cast<int>(cycle_times.size()), summary.task_cycles);
  EXPECT_EQ(rows.back().cycles, summary.task_cycles);
  EXPECT_EQ(json["task_cycles"], summary.task_cycles);
  int cycles = 0;
  for (const LogRow& r : rows) {
    ASSERT_GE(r.cycles, cycles) << r.t;
    ASSERT_LE(r.cycles, cycles + 1) << r.t;
    if (r.cycles == cycles + 1) {
      EXPECT_NEAR(cycle_times[cycles], r.t + 0.01, 1e-9) << "cycle " << cycles;
      if (cycles > 0) {
        EXPECT_GT(cycle_times[cycles], cycle_times[cycles - 1]);
      }
      cycles = r.cycles;
    }
  }
  EXPECT_EQ(cycles, summary.task_cycles);
  EXPECT_NEAR(*summary.t_task, cycle_times[summary.cycles_nominal - 1], 1e-12);
}

TEST_F(RunTest, NominalTaskIsTheRolloutAtFullSpeed) {
  TrajectoryOptions options = TrajectoryOptions::ForPanda(0.5);
  const PandaVector q0 = Panda().q_ready;
  PandaVector q1 = q0;
  q1[0] += 0.5;
  const Trajectory trajectory(q0, {Eigen::VectorXd(q0), Eigen::VectorXd(q1)}, options);
  const double cycle = trajectory.nominal_cycle_duration();
  const NominalTask task = CalcNominalTask(trajectory, 1000, 0.01);  // 10 s
  EXPECT_EQ(task.cycles, static_cast<int>(std::floor(10.0 / cycle + 1e-9)));
  ASSERT_TRUE(task.t_task.has_value());
  EXPECT_NEAR(*task.t_task, task.cycles * cycle, 0.011);
  EXPECT_NEAR(task.path_time, 10.0, 1e-9);
  EXPECT_EQ(trajectory.path_time(), 0.0);  // rolled out on a copy
  EXPECT_EQ(CalcNominalTask(trajectory, 0, 0.01).cycles, 0);
}

TEST_F(RunTest, PredictiveModeGivesTheSameLogForTheSameSeed) {
  Scenario scenario = ShortScenario("mode: none", "mode: gp");
  scenario.data.duration = 0.3;
  const std::string first = RunLog(scenario, Options());
  EXPECT_EQ(RunLog(scenario, Options()), first);
}

TEST_F(RunTest, ThePiecesRunAloneOnARunState) {
  Scenario scenario = ShortScenario("mode: none", "mode: oracle");
  RunOptions options = Options();
  options.no_video = true;
  RunState state(scenario, options);
  EXPECT_EQ(state.num_control_steps, 60);
  EXPECT_EQ(state.update_stride, 4);
  ASSERT_NE(state.forecaster, nullptr);
  EXPECT_EQ(state.forecaster->source(), ForecastSource::kOracle);
  // Sense: the true person and the robot at t = 0.
  Sense(&state);
  EXPECT_EQ(state.sensed.t, 0.0);
  EXPECT_EQ(state.sensed.human.size(), static_cast<size_t>(kNumHumanParts));
  EXPECT_EQ(state.sensed.robot.size(), PandaCapsules().size());
  EXPECT_TRUE(state.sensed.contacts.empty());
  // Predict: the oracle's regions at step j hold keyframe j.
  Predict(&state);
  ASSERT_TRUE(state.forecast.have);
  EXPECT_EQ(state.forecast.update.keyframe, 0);
  EXPECT_EQ(state.forecast.update.regions.size(), 50u);
  HumanPose pose;
  state.replay.CalcKeyframePose(7, &pose);
  EXPECT_EQ(state.forecast.update.occupancy_W.mean_p_HJ[7], pose.p_WJ);
  // Control: the controller saw the regions and the plan.
  Control(&state);
  EXPECT_EQ(state.input.human.predicted.size(), 50u);
  EXPECT_FALSE(state.input.human.forecast_failed);
  EXPECT_EQ(state.out.state, ControllerState::kNominal);
  // Act, Record, StepPhysics: one row, the path advanced by alpha dt.
  Act(&state);
  EXPECT_NEAR(state.trajectory.path_time(), state.alpha * state.control_dt, 1e-12);
  Record(&state);
  EXPECT_EQ(CountLines(state.log_csv), 2);
  StepPhysics(&state);
  EXPECT_EQ(state.steps_done, 1);
  EXPECT_NEAR(state.scene.data()->time, state.control_dt, 1e-12);
  const RunSummary summary = Summarize(state);
  EXPECT_FALSE(summary.complete);  // 1 of 60 steps
  EXPECT_NEAR(summary.t_end, 0.01, 1e-12);
  EXPECT_EQ(summary.prediction.num_updates, 1);
  // A failing forecaster at the next update clears the forecast and flags the controller input.
  state.step = 4;
  state.options.fail_prediction_at_update = 1;
  Sense(&state);
  Predict(&state);
  EXPECT_FALSE(state.forecast.have);
  EXPECT_TRUE(state.forecast.failed);
  EXPECT_THAT(state.forecast.error, HasSubstr("injected failure"));
  Control(&state);
  EXPECT_TRUE(state.input.human.forecast_failed);
  EXPECT_TRUE(state.input.human.predicted.empty());
}

}  // namespace
}  // namespace foresight::sim
