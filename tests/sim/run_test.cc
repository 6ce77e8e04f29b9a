// Tests src/sim/run.cc: a short run writes every output (log rows per control step, a complete
// summary, the resolved scenario, an MP4 with the expected frame count), an interrupted run
// still writes its summary with "complete": false, and bad input fails before any output. With
// the GP predictor (the default model, few samples to stay fast): the pred_* log columns, the
// summary's "prediction" block, and a missing or corrupt model failing before any output.
#include "foresight/sim/run.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/scenario.h"
#include "mujoco_fixture.h"

namespace foresight::sim {
namespace {

using ::testing::HasSubstr;

constexpr const char* kShortScenario = R"(
name: short
physics_timestep: 0.002
control_period: 0.01
data:
  subject: S9
  action: directions
  subaction: 1
  start_frame: 0
  duration: 0.6
person:
  position: [1.2, 0.0, 0.0]
  yaw_deg: 180
robot:
  waypoints:
    - [0.45, 0.25, 0.85]
    - [0.40, 0.00, 1.05]
  dwell_time: 0.1
controller:
  mode: none
recording:
  video: true
  width: 96
  height: 72
  fps: 10
predictor:
  samples: 16
)";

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
    std::string text = kShortScenario;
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
  EXPECT_THAT(log, HasSubstr(",NOMINAL,"));  // mode none never leaves NOMINAL
  // The summary's d_min is the minimum of the logged d column.
  std::istringstream rows(log);
  std::string line;
  std::getline(rows, line);
  double d_min_logged = 1e9;
  while (std::getline(rows, line)) {
    d_min_logged = std::min(d_min_logged, std::stod(line.substr(line.find(',') + 1)));
  }
  EXPECT_NEAR(summary.d_min, d_min_logged, 1e-5);
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
  EXPECT_EQ(json["complete"], true);
  EXPECT_EQ(json["n_contact"], 0);
  EXPECT_NEAR(json["d_min"].get<double>(), summary.d_min, 1e-12);
  EXPECT_TRUE(json.contains("rtf"));
  EXPECT_TRUE(json.contains("task_cycles"));
  EXPECT_EQ(json["d_min_by_part"].size(), 14u);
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
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
  EXPECT_EQ(json["complete"], false);
  EXPECT_EQ(json["error"], "interrupted");
  EXPECT_TRUE(std::filesystem::exists(options.out_dir / "log.csv"));
  EXPECT_FALSE(std::filesystem::exists(options.out_dir / "video.mp4"));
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

TEST_F(RunTest, ReactiveControllerKeepsTheRobotOutOfAnApproachingPerson) {
  // The person stands right at the table edge in front of the robot's path: with the reactive
  // controller the robot slows or stops and there is no contact.
  Scenario scenario = ShortScenario("mode: none", "mode: reactive");
  scenario.person.position = Eigen::Vector3d(0.75, 0.0, 0.0);
  scenario.data.duration = 1.0;
  RunOptions options = Options();
  options.no_video = true;
  const RunSummary summary = RunScenario(scenario, options);
  EXPECT_TRUE(summary.complete);
  EXPECT_LT(summary.alpha_mean, 1.0);
  EXPECT_EQ(summary.n_contact, 0);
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
  ASSERT_EQ(header.size(), 13u);
  EXPECT_EQ(header[11], "pred_age");
  EXPECT_EQ(header[12], "pred_d_min");
  int n = 0;
  while (std::getline(rows, line)) {
    SCOPED_TRACE(line);
    const std::vector<std::string> f = Fields(line);
    ASSERT_EQ(f.size(), 13u);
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
    ++n;
  }
  EXPECT_EQ(n, 60);
  const nlohmann::json json = foresight::testing::LoadJson(options.out_dir / "summary.json");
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
  EXPECT_GE(h["coverage"].get<double>(), 0.0);
  EXPECT_LE(h["coverage"].get<double>(), 1.0);
  EXPECT_GT(h["mpjpe"].get<double>(), 0.0);
  EXPECT_LT(h["mpjpe"].get<double>(), 0.5);
  // At least the smallest body radius plus Z_d.
  EXPECT_GT(h["region_radius_mean"].get<double>(), 0.06 + 0.02);
  EXPECT_EQ(p["horizons"]["1.0"]["num_updates"], 0);
  EXPECT_TRUE(p["horizons"]["2.0"]["coverage"].is_null());
  // The resolved scenario keeps the predictor section.
  const Scenario again = ReadScenario(options.out_dir / "scenario.yaml");
  EXPECT_EQ(again.predictor.samples, 16);
  EXPECT_EQ(again.predictor.forecaster, ForecasterKind::kGp);
}

TEST_F(RunTest, SameSeedGivesTheSameLog) {
  const Scenario scenario = ShortScenario("duration: 0.6", "duration: 0.2");
  RunOptions options = Options();
  options.no_video = true;
  RunScenario(scenario, options);
  const std::string first = ReadFile(options.out_dir / "log.csv");
  RunScenario(scenario, options);
  EXPECT_EQ(ReadFile(options.out_dir / "log.csv"), first);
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
    ASSERT_EQ(f.size(), 13u) << line;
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

}  // namespace
}  // namespace foresight::sim
