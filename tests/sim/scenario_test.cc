// Tests src/sim/scenario.cc: every shipped scenario loads; each validation error names the file,
// the 1-based line:column and the key; defaults; the resolved write-back round trips.
#include "foresight/sim/scenario.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "common/test_util.h"
#include "foresight/predictor/error.h"
#include "scenario_texts.h"

namespace foresight::sim {
namespace {

using ::foresight::testing::DataRoot;
using ::foresight::testing::ScratchDir;
using ::testing::HasSubstr;
using ::testing::StartsWith;

using test_scenarios::kMinimal;  // line numbers below refer to it

// The running test's scratch folder, emptied once per test (ScratchDir empties it on every call,
// which would remove anything a test put there before calling ErrorOf, such as a data root).
std::filesystem::path CaseDir() {
  static std::string test;
  static std::filesystem::path dir;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string name = std::string(info->test_suite_name()) + "." + info->name();
  if (name != test) {
    dir = ScratchDir();
    test = name;
  }
  return dir;
}

// The controller section's keys as the errors list them.
const std::string kControllerKeys =
    "mode, human_speed_rule, scaling_law, iso_floor, leave_regions, reroute, "
    "reroute_max_candidates, "
    "human_speed, reaction_time, braking_deceleration, max_stop_time, intrusion_distance, "
    "human_uncertainty, robot_uncertainty, contact_speed_max, alpha_increase_rate, resume_delay, "
    "resume_margin, resume_alpha, check_horizon, stop_hold, max_prediction_age, reroute_alpha, "
    "reroute_delay, reroute_min_alpha, reroute_min_gain, reroute_min_interval, reroute_lift, "
    "reroute_shift, reroute_clear_time)";

std::filesystem::path Write(const std::string& text, const std::string& name = "case.yaml") {
  const auto path = CaseDir() / name;
  std::ofstream(path) << text;
  return path;
}

// The message of the InputError that reading `text` throws ("" if it does not throw).
std::string ErrorOf(const std::string& text, const std::filesystem::path& data_root = {}) {
  const auto path = Write(text);
  try {
    ReadScenario(path, data_root);
  } catch (const InputError& e) {
    const std::string message = e.what();
    // Every message starts with the file's path.
    EXPECT_THAT(message, StartsWith(path.string() + ":"));
    return message.substr(path.string().size() + 1);
  }
  return "";
}

TEST(ScenarioTest, EveryShippedScenarioLoadsWithItsData) {
  const std::filesystem::path dir = FORESIGHT_SCENARIOS_DIR;
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    const Scenario s = ReadScenario(entry.path(), DataRoot());
    EXPECT_EQ(s.name, entry.path().stem().string());
    EXPECT_TRUE(s.data.sequence.subject == "S9" || s.data.sequence.subject == "S11")
        << "scenarios use the test subjects";
    EXPECT_GE(s.robot.waypoints.size(), 2u);
    ++count;
  }
  EXPECT_GE(count, 4);
  const Scenario smoke = ReadScenario(dir / "smoke.yaml", DataRoot());
  EXPECT_EQ(smoke.data.duration, 3.0);
  EXPECT_EQ(smoke.recording.width, 320);
  EXPECT_EQ(smoke.recording.height, 240);
  EXPECT_TRUE(smoke.recording.video);
  const Scenario walking = ReadScenario(dir / "walking_approach.yaml", DataRoot());
  EXPECT_TRUE(walking.person.apply_root_motion);
  EXPECT_EQ(walking.data.sequence.action, "walking");
}

TEST(ScenarioTest, MinimalScenarioGetsDefaults) {
  const Scenario s = ParseScenario(kMinimal, "dir/minimal.yaml");
  EXPECT_EQ(s.name, "minimal");
  EXPECT_EQ(s.seed, 1u);
  EXPECT_EQ(s.physics_timestep, 0.002);
  EXPECT_EQ(s.control_period, 0.01);
  EXPECT_EQ(s.data.sequence.subject, "S9");
  EXPECT_EQ(s.data.sequence.subaction, 1);
  EXPECT_EQ(s.data.start_frame, 0);
  EXPECT_EQ(s.person.yaw, 0.0);
  EXPECT_FALSE(s.person.apply_root_motion);
  EXPECT_EQ(s.robot.base_position, Eigen::Vector3d(0, 0, 0.75));
  ASSERT_EQ(s.robot.waypoints.size(), 2u);
  EXPECT_EQ(s.robot.waypoints[1], Eigen::Vector3d(0.45, -0.25, 0.85));
  EXPECT_EQ(s.robot.profile, SegmentProfile::kQuintic);
  EXPECT_EQ(s.controller.mode, ControllerMode::kReactive);
  EXPECT_EQ(s.controller.ssm.reaction_time, 0.15);
  EXPECT_EQ(s.recording.camera, "overview");
  EXPECT_EQ(s.recording.width, 640);
  EXPECT_TRUE(s.recording.regions);
  // The GP predictor with the default model is on unless a scenario says otherwise.
  EXPECT_EQ(s.predictor.forecaster, ForecasterKind::kGp);
  EXPECT_EQ(s.predictor.model, "");
  EXPECT_EQ(s.predictor.samples, 200);
  EXPECT_EQ(s.predictor.sampling, SamplingMode::kCoherent);
  EXPECT_EQ(s.predictor.update_period, 0.04);
  EXPECT_EQ(s.predictor.kappa, 2.80);
  EXPECT_TRUE(s.predictor.root_motion);
  EXPECT_EQ(s.predictor.root_model, "auto");
  EXPECT_EQ(s.predictor.occupancy, "linearized");
  EXPECT_EQ(s.predictor.root_acceleration_sd, 0.5);
}

TEST(ScenarioTest, ReadsThePredictorSection) {
  const Scenario s = ParseScenario(std::string(kMinimal) + R"(predictor:
  forecaster: none
  model: models/p2_6d.fsgp
  samples: 50
  sampling: independent
  update_period: 0.08
  kappa: 1.96
  root_motion: false
  root_acceleration_sd: 0.25
recording:
  regions: false
)",
                                   "p.yaml");
  EXPECT_EQ(s.predictor.forecaster, ForecasterKind::kNone);
  EXPECT_EQ(s.predictor.model, "models/p2_6d.fsgp");
  EXPECT_EQ(s.predictor.samples, 50);
  EXPECT_EQ(s.predictor.sampling, SamplingMode::kIndependent);
  EXPECT_EQ(s.predictor.update_period, 0.08);
  EXPECT_EQ(s.predictor.kappa, 1.96);
  EXPECT_FALSE(s.predictor.root_motion);
  EXPECT_EQ(s.predictor.root_acceleration_sd, 0.25);
  EXPECT_FALSE(s.recording.regions);
  // An empty model means the default.
  EXPECT_EQ(
      ParseScenario(std::string(kMinimal) + "predictor:\n  model:\n", "q.yaml").predictor.model,
      "");
  // Without update_period the default 25 Hz is rounded to whole control periods.
  EXPECT_NEAR(
      ParseScenario(std::string(kMinimal) + "control_period: 0.03\nphysics_timestep: 0.002\n",
                    "r.yaml")
          .predictor.update_period,
      0.03, 1e-15);
}

TEST(ScenarioTest, PredictorErrorsNameLineColumnAndKey) {
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "predictor:\n  sample: 10\n"),
            "12:3: unknown key 'sample' in predictor (known keys: forecaster, model, samples, "
            "sampling, update_period, kappa, occupancy, root_motion, root_model, "
            "root_acceleration_sd, calibration)");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "predictor:\n  forecaster: lstm\n"),
            "12:15: 'predictor.forecaster' = 'lstm'; must be one of gp, none");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "predictor:\n  sampling: joint\n"),
            "12:13: 'predictor.sampling' = 'joint'; must be one of coherent, independent");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "predictor:\n  samples: 0\n"),
            "12:12: 'predictor.samples' = 0 is out of range; must be in [1, 10000]");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "predictor:\n  update_period: 0.045\n"),
            "12:18: 'predictor.update_period' = 0.045 is out of range; must be a whole multiple "
            "of control_period = 0.01");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "predictor:\n  kappa: -1\n"),
            "12:10: 'predictor.kappa' = -1 is out of range; must be in (0, 10]");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "predictor:\n  root_motion: yes please\n"),
            "12:16: 'predictor.root_motion' must be true or false, got 'yes please'");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "predictor:\n  root_model: lstm\n"),
            "12:15: 'predictor.root_model' = 'lstm'; must be one of auto, learned, "
            "constant_velocity");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "predictor:\n  occupancy: unscented\n"),
            "12:14: 'predictor.occupancy' = 'unscented'; must be one of linearized, sampled");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "recording:\n  regions: 3\n"),
            "12:12: 'recording.regions' must be true or false, got '3'");
  EXPECT_THAT(ErrorOf(std::string(kMinimal) + "predictor: gp\n"),
              StartsWith("11:12: 'predictor' must be a mapping of keys (known keys: forecaster, "));
}

TEST(ScenarioTest, ConvertsYawDegreesAndReadsControllerKeys) {
  const Scenario s = ParseScenario(std::string(kMinimal) + R"(controller:
  mode: none
  human_speed_rule: fixed
  human_speed: 1.2
  reaction_time: 0.1
  scaling_law: exact
)",
                                   "x.yaml");
  EXPECT_EQ(s.controller.mode, ControllerMode::kNone);
  EXPECT_EQ(s.controller.ssm.human_speed_rule, HumanSpeedRule::kFixed);
  EXPECT_EQ(s.controller.ssm.human_speed, 1.2);
  EXPECT_EQ(s.controller.ssm.reaction_time, 0.1);
  EXPECT_EQ(s.controller.ssm.scaling_law, ScalingLaw::kExact);
  const std::string with_yaw = R"(data: {subject: S9, action: walking, duration: 3}
person: {position: [1, 0, 0], yaw_deg: -90}
robot: {waypoints: [[0.45, 0.25, 0.85], [0.45, -0.25, 0.85]]}
)";
  EXPECT_NEAR(ParseScenario(with_yaw, "y.yaml").person.yaw, -std::numbers::pi / 2, 1e-15);
}

TEST(ScenarioTest, UnknownKeyNamesLineColumnSectionAndKnownKeys) {
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "controller:\n  reaction_tme: 0.1\n"),
            "12:3: unknown key 'reaction_tme' in controller (known keys: " + kControllerKeys);
  EXPECT_EQ(
      ErrorOf(std::string(kMinimal) + "sede: 3\n"),
      "11:1: unknown key 'sede' in the scenario (known keys: name, seed, physics_timestep, "
      "control_period, data, person, robot, controller, recording, predictor, vary, sensing)");
  const std::string person_typo = R"(data:
  subject: S9
  action: walking
  duration: 3.0
person:
  position: [1.0, 0.0, 0.0]
  yaw: 90
)";
  EXPECT_THAT(ErrorOf(person_typo),
              StartsWith("7:3: unknown key 'yaw' in person (known keys: position, yaw_deg, "));
}

TEST(ScenarioTest, DuplicateKeyIsAnError) {
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "  waypoints: []\n"),
            "11:3: duplicate key 'robot.waypoints'");
}

TEST(ScenarioTest, WrongTypeNamesTheKey) {
  const std::string text = R"(data:
  subject: S9
  action: walking
  duration: three
)";
  EXPECT_EQ(ErrorOf(text), "4:13: 'data.duration' must be a number, got 'three'");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "seed: 1.5\n"),
            "11:7: 'seed' must be an integer, got '1.5'");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "recording:\n  video: maybe\n"),
            "12:10: 'recording.video' must be true or false, got 'maybe'");
  const std::string bad_vector = R"(data:
  subject: S9
  action: walking
  duration: 3.0
person:
  position: [1.0, 0.0]
)";
  EXPECT_EQ(ErrorOf(bad_vector), "6:13: 'person.position' must be a list of 3 numbers [x, y, z]");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "controller: reactive\n"),
            "11:13: 'controller' must be a mapping of keys (known keys: " + kControllerKeys);
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "controller:\n  mode: predictive\n"),
            "12:9: 'controller.mode' = 'predictive'; must be one of none, reactive, "
            "constant_velocity, gp, oracle");
}

TEST(ScenarioTest, MissingRequiredFieldNamesTheKeyPath) {
  const std::string no_action = R"(data:
  subject: S9
  duration: 3.0
person:
  position: [1.0, 0.0, 0.0]
)";
  // The position of the section the key is missing from.
  EXPECT_EQ(ErrorOf(no_action), "2:3: missing required key 'data.action'");
  const std::string no_robot = R"(data:
  subject: S9
  action: walking
  duration: 3.0
person:
  position: [1.0, 0.0, 0.0]
)";
  EXPECT_EQ(ErrorOf(no_robot), "1:1: missing required key 'robot'");
  const std::string empty_value = R"(data:
  subject: S9
  action:
  duration: 3.0
)";
  EXPECT_EQ(ErrorOf(empty_value), "3:3: 'data.action' has no value");
}

TEST(ScenarioTest, OutOfRangeValuesNameKeyAndRange) {
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "  joint_speed_fraction: 1.5\n"),
            "11:25: 'robot.joint_speed_fraction' = 1.5 is out of range; must be in (0, 1]");
  // SsmOptions::IsValid's complaint, pointed at the key.
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "controller:\n  reaction_time: -0.1\n"),
            "12:18: 'controller.reaction_time' = -0.1 is out of range; must be >= 0");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "recording:\n  width: 321\n"),
            "12:10: 'recording.width' = 321 is out of range; must be even and in [16, 4096] px");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "recording:\n  camera: ceiling\n"),
            "12:11: 'recording.camera' = 'ceiling'; must be one of overview, side, top");
  const std::string subaction = R"(data:
  subject: S9
  action: walking
  subaction: 3
  duration: 3.0
)";
  EXPECT_EQ(ErrorOf(subaction), "4:14: 'data.subaction' = 3 is out of range; must be 1 or 2");
  const std::string subject = R"(data:
  subject: S4
  action: walking
  duration: 3.0
)";
  EXPECT_EQ(ErrorOf(subject),
            "2:12: 'data.subject' = 'S4'; must be one of S1, S5, S6, S7, S8, S9, S11");
  std::string far_waypoint = kMinimal;  // its second waypoint out of reach
  const std::string second = "    - [0.45, -0.25, 0.85]";
  far_waypoint.replace(far_waypoint.find(second), second.size(), "    - [1.2, 0.0, 0.85]");
  EXPECT_THAT(ErrorOf(far_waypoint),
              StartsWith("10:7: 'robot.waypoints[1]' is out of range: 1.22"));
  EXPECT_THAT(ErrorOf(far_waypoint), HasSubstr("beyond the Panda's reach of 0.855 m"));
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "control_period: 0.005\nphysics_timestep: 0.002\n"),
            "11:17: 'control_period' = 0.005 is out of range; must be a whole multiple of "
            "physics_timestep = 0.002");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "physics_timestep: .nan\n"),
            "11:19: 'physics_timestep' must be a finite number, got '.nan'");
}

TEST(ScenarioTest, MissingRecordingIsAnErrorBeforeAnyRun) {
  // A data root whose dataset/S9 holds other recordings but not walking_1 (walking_2, and
  // walking_1 under another subject).
  const auto root = CaseDir() / "root_without_walking_1";
  const std::filesystem::path real = DataRoot() / "dataset";
  std::filesystem::create_directories(root / "dataset" / "S9");
  std::filesystem::create_directories(root / "dataset" / "S11");
  std::filesystem::copy_file(real / "S9" / "walking_2.txt.gz",
                             root / "dataset" / "S9" / "walking_2.txt.gz");
  std::filesystem::copy_file(real / "S11" / "walking_1.txt.gz",
                             root / "dataset" / "S11" / "walking_1.txt.gz");
  const std::string message = ErrorOf(kMinimal, root);
  ASSERT_TRUE(std::filesystem::is_directory(root / "dataset" / "S9"));  // still there
  EXPECT_EQ(message,
            "2:12: recording S9/walking_1 (data.subject, data.action, data.subaction) "
            "not found under " +
                (root / "dataset").string());
  // The control: the same root with the recording added reads without error.
  std::filesystem::copy_file(real / "S9" / "walking_1.txt.gz",
                             root / "dataset" / "S9" / "walking_1.txt.gz");
  EXPECT_EQ(ErrorOf(kMinimal, root), "");
  EXPECT_EQ(ReadScenario(Write(kMinimal), root).data.sequence.subject, "S9");
}

TEST(ScenarioTest, DurationLongerThanTheRecordingIsOutOfRange) {
  const std::string text = R"(data:
  subject: S9
  action: walking
  duration: 3000.0
person:
  position: [1.0, 0.0, 0.0]
robot:
  waypoints: [[0.45, 0.25, 0.85], [0.45, -0.25, 0.85]]
)";
  const std::string message = ErrorOf(text, DataRoot());
  EXPECT_THAT(message, StartsWith("4:13: 'data.duration' = 3000 s from 'data.start_frame' = 0 is "
                                  "out of range: S9/walking_1 has "));
  EXPECT_THAT(message, HasSubstr("needs frame 150000"));
}

TEST(ScenarioTest, VariationsAreDrawnFromTheSeedInsideTheirRanges) {
  const std::string text = std::string(kMinimal) + R"(vary:
  clips:
    - {subject: S9, action: walking, subaction: 1}
    - {subject: S11, action: phoning}
  start_frame: [0, 400]
  position_x: [0.9, 1.2]
  position_y: [-0.2, 0.2]
  yaw_deg: [160, 200]
  speed: [0.8, 1.2]
  mirror: 0.25
)";
  const Scenario s = ParseScenario(text, "vary.yaml", DataRoot());
  ASSERT_EQ(s.vary.clips.size(), 2u);
  EXPECT_EQ(s.vary.clips[1].subaction, 1);
  // The ranges survive a round trip through the YAML a run writes before drawing.
  const Scenario back = ParseScenario(WriteScenarioYaml(s), "back.yaml");
  EXPECT_EQ(back.vary.clips[1].subject, "S11");
  EXPECT_EQ(back.vary.position_x->hi, 1.2);
  EXPECT_NEAR(back.vary.yaw->lo, 160 * std::numbers::pi / 180, 1e-12);
  EXPECT_EQ(back.vary.speed->lo, 0.8);
  EXPECT_EQ(back.vary.mirror, 0.25);
  int clip_s11 = 0, mirrored = 0;
  double x_min = 10, x_max = -10;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    Scenario seeded = s;
    seeded.seed = seed;
    const Scenario d = DrawScenarioVariations(seeded);
    EXPECT_TRUE(d.vary.empty());
    EXPECT_GE(d.data.start_frame, 0);
    EXPECT_LE(d.data.start_frame, 400);
    EXPECT_GE(d.person.position.x(), 0.9);
    EXPECT_LE(d.person.position.x(), 1.2);
    EXPECT_GE(d.person.position.y(), -0.2);
    EXPECT_LE(d.person.position.y(), 0.2);
    EXPECT_GE(d.person.yaw, 160 * std::numbers::pi / 180 - 1e-12);
    EXPECT_LE(d.person.yaw, 200 * std::numbers::pi / 180 + 1e-12);
    EXPECT_EQ(d.person.position.z(), 0.0);  // not varied
    EXPECT_GE(d.data.speed, 0.8);
    EXPECT_LE(d.data.speed, 1.2);
    mirrored += d.data.mirror ? 1 : 0;
    clip_s11 += d.data.sequence.subject == "S11" ? 1 : 0;
    x_min = std::min(x_min, d.person.position.x());
    x_max = std::max(x_max, d.person.position.x());
    // The same seed draws the same person; the drawn scenario has nothing left to draw.
    const Scenario again = DrawScenarioVariations(seeded);
    EXPECT_EQ(again.person.position, d.person.position);
    EXPECT_EQ(again.data.start_frame, d.data.start_frame);
    EXPECT_EQ(again.data.sequence.ToString(), d.data.sequence.ToString());
    EXPECT_EQ(again.data.speed, d.data.speed);
    EXPECT_EQ(again.data.mirror, d.data.mirror);
    EXPECT_EQ(WriteScenarioYaml(d).find("\nvary:"), std::string::npos);
  }
  // Both clips and the whole range are drawn (200 uniform draws).
  EXPECT_GT(clip_s11, 60);
  EXPECT_LT(clip_s11, 140);
  EXPECT_GT(mirrored, 25);  // 200 draws at 0.25: 50 +- 6
  EXPECT_LT(mirrored, 75);
  EXPECT_LT(x_min, 0.92);
  EXPECT_GT(x_max, 1.18);
  // Without a vary section nothing changes.
  const Scenario fixed = ParseScenario(kMinimal, "fixed.yaml");
  EXPECT_EQ(WriteScenarioYaml(DrawScenarioVariations(fixed)), WriteScenarioYaml(fixed));
}

TEST(ScenarioTest, ReadsTheSensingSection) {
  const Scenario s = ParseScenario(
      std::string(kMinimal) + "sensing:\n  latency: 0.08\n  dropout: 0.25\n", "s.yaml");
  EXPECT_EQ(s.sensing.latency, 0.08);
  EXPECT_EQ(s.sensing.dropout, 0.25);
  EXPECT_TRUE(ParseScenario(kMinimal, "m.yaml").sensing.empty());
  const Scenario back = ParseScenario(WriteScenarioYaml(s), "back.yaml");
  EXPECT_EQ(back.sensing.latency, 0.08);
  EXPECT_EQ(back.sensing.dropout, 0.25);
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "sensing:\n  latency: 0.05\n"),
            "12:12: 'sensing.latency' = 0.05 is out of range; must be a multiple of 0.04 s in "
            "[0, 1] s (25 Hz frames)");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "sensing:\n  dropout: 1\n"),
            "12:12: 'sensing.dropout' = 1 is out of range; must be in [0, 0.9]");
  EXPECT_THAT(ErrorOf(std::string(kMinimal) + "sensing:\n  noise: 0.01\n"),
              HasSubstr("unknown key 'noise' in sensing (known keys: latency, dropout, "
                        "position_noise)"));
}

TEST(ScenarioTest, VariationErrorsNameTheKey) {
  const std::string base = std::string(kMinimal) + "vary:\n";
  EXPECT_EQ(ErrorOf(base + "  position_x: [1.2, 0.9]\n"),
            "12:15: 'vary.position_x' = [1.2, 0.9] is empty; lo must be <= hi");
  EXPECT_EQ(ErrorOf(base + "  yaw_deg: [0, 400]\n"),
            "12:12: 'vary.yaw_deg' = [0, 400] is out of range; must be within [-360, 360] "
            "deg");
  EXPECT_EQ(ErrorOf(base + "  start_frame: 5\n"),
            "12:16: 'vary.start_frame' must be a range [lo, hi]");
  EXPECT_THAT(ErrorOf(base + "  clips: [{subject: S9, action: running}]\n"),
              HasSubstr("'vary.clips[0].action' = 'running'; must be one of"));
  EXPECT_THAT(ErrorOf(base + "  speeds: [1, 2]\n"), HasSubstr("unknown key 'speeds' in vary"));
  EXPECT_EQ(ErrorOf(base + "  speed: [0.5, 5]\n"),
            "12:10: 'vary.speed' = [0.5, 5] is out of range; must be within [0.25, 4] (replay "
            "speed)");
  EXPECT_EQ(ErrorOf(base + "  mirror: 1.5\n"),
            "12:11: 'vary.mirror' = 1.5 is out of range; must be a probability in [0, 1]");
  // The fastest replay must still hold the run: 3 s of S9/walking_1 at 4x needs 12 s of it.
  EXPECT_THAT(ErrorOf(base + "  start_frame: [0, 1600]\n  speed: [1, 4]\n", DataRoot()),
              HasSubstr("frames (50 Hz at speed 4) and this needs frame 1750"));
  // Every clip must hold the run from the latest start frame the range allows.
  EXPECT_THAT(ErrorOf(base + "  start_frame: [0, 100000]\n", DataRoot()),
              HasSubstr("from the largest 'vary.start_frame' = 100000 is out of range"));
  EXPECT_THAT(ErrorOf(base + "  clips: [{subject: S9, action: walking, subaction: 2}, {subject: "
                             "S9, action: discussion}]\n",
                      DataRoot()),
              HasSubstr("(vary.clips[1]) not found under"));
}

TEST(ScenarioTest, SyntaxErrorsAndEmptyFilesArePlaced) {
  EXPECT_THAT(ErrorOf("data:\n  subject: [S9\n"), StartsWith("3:1: YAML syntax error: "));
  EXPECT_EQ(
      ErrorOf(""),
      "1:1: the scenario is empty (known keys: name, seed, physics_timestep, "
      "control_period, data, person, robot, controller, recording, predictor, vary, sensing)");
  EXPECT_THAT(ErrorOf("- 1\n- 2\n"), StartsWith("1:1: the scenario must be a mapping of keys"));
}

TEST(ScenarioTest, UnreadableFileIsAnInputError) {
  EXPECT_THROW(ReadScenario(ScratchDir() / "missing.yaml"), InputError);
}

// The predictive controller keys and the region calibration: parsed, range-checked by key,
// round-tripped; mode gp needs the GP forecaster.
TEST(ScenarioTest, PredictiveControllerKeysAndCalibration) {
  const Scenario s = ParseScenario(std::string(kMinimal) + R"(controller:
  mode: oracle
  check_horizon: 0.3
  stop_hold: 0.25
  iso_floor: true
  reroute: false
  reroute_max_candidates: 2
predictor:
  calibration: [1.5]
)",
                                   "p.yaml");
  EXPECT_EQ(s.controller.mode, ControllerMode::kOracle);
  EXPECT_EQ(s.controller.predictive.check_horizon, 0.3);
  EXPECT_TRUE(s.controller.predictive.iso_floor);
  EXPECT_FALSE(s.controller.predictive.reroute);
  EXPECT_EQ(s.controller.predictive.reroute_max_candidates, 2);
  EXPECT_EQ(s.predictor.calibration, std::vector<double>{1.5});
  const Scenario back = ParseScenario(WriteScenarioYaml(s), "back.yaml");
  EXPECT_EQ(back.controller.predictive.check_horizon, 0.3);
  EXPECT_EQ(back.controller.predictive.stop_hold, 0.25);
  EXPECT_TRUE(back.controller.predictive.iso_floor);
  EXPECT_EQ(back.predictor.calibration, std::vector<double>{1.5});
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "controller:\n  check_horizon: 3\n"),
            "12:18: 'controller.check_horizon' = 3 is out of range; must be in (0, 2]");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "controller:\n  stop_hold: -0.1\n"),
            "12:14: 'controller.stop_hold' = -0.1 is out of range; must be in [0, 2]");
  EXPECT_EQ(ErrorOf(std::string(kMinimal) + "predictor:\n  calibration: [1, 0.5]\n"),
            "12:20: 'predictor.calibration[1]' = 0.5 is out of range; must be in [1, 10]");
  EXPECT_THAT(ErrorOf(std::string(kMinimal) + "predictor:\n  calibration: [1, 1, 1]\n"),
              HasSubstr("has 3 values"));
  EXPECT_THAT(
      ErrorOf(std::string(kMinimal) + "controller:\n  mode: gp\npredictor:\n  forecaster: none\n"),
      HasSubstr("'controller.mode' = gp needs 'predictor.forecaster' = gp"));
}

TEST(ScenarioTest, ResolvedWriteBackRoundTrips) {
  const std::filesystem::path dir = FORESIGHT_SCENARIOS_DIR;
  for (const char* name :
       {"smoke.yaml", "walking_approach.yaml", "shared_table.yaml", "reach_across.yaml"}) {
    SCOPED_TRACE(name);
    const Scenario a = ReadScenario(dir / name);
    const std::string text = WriteScenarioYaml(a);
    const Scenario b = ParseScenario(text, "resolved.yaml");
    EXPECT_EQ(WriteScenarioYaml(b), text);  // a fixed point
    EXPECT_EQ(b.name, a.name);
    EXPECT_EQ(b.seed, a.seed);
    EXPECT_EQ(b.physics_timestep, a.physics_timestep);
    EXPECT_EQ(b.control_period, a.control_period);
    EXPECT_EQ(b.data.sequence, a.data.sequence);
    EXPECT_EQ(b.data.start_frame, a.data.start_frame);
    EXPECT_EQ(b.data.duration, a.data.duration);
    EXPECT_EQ(b.data.speed, a.data.speed);
    EXPECT_EQ(b.data.mirror, a.data.mirror);
    EXPECT_EQ(b.person.position, a.person.position);
    EXPECT_NEAR(b.person.yaw, a.person.yaw, 1e-15);
    EXPECT_EQ(b.person.apply_root_motion, a.person.apply_root_motion);
    EXPECT_EQ(b.robot.base_position, a.robot.base_position);
    EXPECT_EQ(b.robot.waypoints, a.robot.waypoints);
    EXPECT_EQ(b.robot.joint_speed_fraction, a.robot.joint_speed_fraction);
    EXPECT_EQ(b.robot.profile, a.robot.profile);
    EXPECT_EQ(b.robot.dwell_time, a.robot.dwell_time);
    EXPECT_EQ(b.controller.mode, a.controller.mode);
    EXPECT_EQ(b.controller.ssm.human_speed_rule, a.controller.ssm.human_speed_rule);
    EXPECT_EQ(b.controller.ssm.scaling_law, a.controller.ssm.scaling_law);
    EXPECT_EQ(b.controller.ssm.reaction_time, a.controller.ssm.reaction_time);
    EXPECT_EQ(b.controller.ssm.resume_alpha, a.controller.ssm.resume_alpha);
    EXPECT_EQ(b.controller.predictive.check_horizon, a.controller.predictive.check_horizon);
    EXPECT_EQ(b.controller.predictive.reroute, a.controller.predictive.reroute);
    EXPECT_EQ(b.recording.video, a.recording.video);
    EXPECT_EQ(b.recording.camera, a.recording.camera);
    EXPECT_EQ(b.recording.width, a.recording.width);
    EXPECT_EQ(b.recording.height, a.recording.height);
    EXPECT_EQ(b.recording.fps, a.recording.fps);
    EXPECT_EQ(b.recording.overlay, a.recording.overlay);
    EXPECT_EQ(b.recording.regions, a.recording.regions);
    EXPECT_EQ(b.predictor.forecaster, a.predictor.forecaster);
    EXPECT_EQ(b.predictor.model, a.predictor.model);
    EXPECT_EQ(b.predictor.samples, a.predictor.samples);
    EXPECT_EQ(b.predictor.sampling, a.predictor.sampling);
    EXPECT_EQ(b.predictor.update_period, a.predictor.update_period);
    EXPECT_EQ(b.predictor.kappa, a.predictor.kappa);
    EXPECT_EQ(b.predictor.root_motion, a.predictor.root_motion);
    EXPECT_EQ(b.predictor.root_model, a.predictor.root_model);
    EXPECT_EQ(b.predictor.occupancy, a.predictor.occupancy);
    EXPECT_EQ(b.predictor.root_acceleration_sd, a.predictor.root_acceleration_sd);
  }
  // The replay's speed and mirroring, away from their defaults.
  std::string warped_text = kMinimal;
  warped_text.insert(warped_text.find("person:"), "  speed: 0.8\n  mirror: true\n");
  const Scenario warped = ParseScenario(warped_text, "w.yaml", DataRoot());
  EXPECT_EQ(warped.data.speed, 0.8);
  EXPECT_TRUE(warped.data.mirror);
  const Scenario warped_back = ParseScenario(WriteScenarioYaml(warped), "resolved.yaml");
  EXPECT_EQ(warped_back.data.speed, 0.8);
  EXPECT_TRUE(warped_back.data.mirror);
  EXPECT_EQ(ErrorOf(warped_text.replace(warped_text.find("0.8"), 3, "0.1")),
            "5:10: 'data.speed' = 0.1 is out of range; must be in [0.25, 4]");
  // Every predictor key, set away from its default, survives the round trip.
  const Scenario custom = ParseScenario(std::string(kMinimal) + R"(predictor:
  forecaster: none
  model: "my models/x.fsgp"
  samples: 31
  sampling: independent
  update_period: 0.12
  kappa: 1.5
  occupancy: sampled
  root_motion: false
  root_model: constant_velocity
  root_acceleration_sd: 0.125
recording:
  regions: false
)",
                                        "c.yaml");
  const std::string custom_text = WriteScenarioYaml(custom);
  const Scenario back = ParseScenario(custom_text, "resolved.yaml");
  EXPECT_EQ(WriteScenarioYaml(back), custom_text);
  EXPECT_EQ(back.predictor.forecaster, ForecasterKind::kNone);
  EXPECT_EQ(back.predictor.model, "my models/x.fsgp");
  EXPECT_EQ(back.predictor.samples, 31);
  EXPECT_EQ(back.predictor.sampling, SamplingMode::kIndependent);
  EXPECT_EQ(back.predictor.update_period, 0.12);
  EXPECT_EQ(back.predictor.kappa, 1.5);
  EXPECT_FALSE(back.predictor.root_motion);
  EXPECT_EQ(back.predictor.occupancy, "sampled");
  EXPECT_EQ(back.predictor.root_model, "constant_velocity");
  EXPECT_EQ(back.predictor.root_acceleration_sd, 0.125);
  EXPECT_FALSE(back.recording.regions);
  EXPECT_THAT(custom_text, HasSubstr("root_acceleration_sd: 0.125\n"));
  // Values are written exactly and readably.
  const std::string text = WriteScenarioYaml(ParseScenario(kMinimal, "m.yaml"));
  EXPECT_THAT(text, HasSubstr("physics_timestep: 0.002\n"));
  EXPECT_THAT(text, HasSubstr("- [0.45, -0.25, 0.85]"));
  EXPECT_THAT(text, HasSubstr("reaction_time: 0.15\n"));
}

}  // namespace
}  // namespace foresight::sim
