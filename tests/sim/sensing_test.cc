// Tests src/sim/sensing.cc and sensing.position_noise (issue 11): the noise of the observed
// skeleton is reproducible per (seed, keyframe) whoever draws first, has the stated spread, moves
// the root pose with the root joint, derives Z_d, and reaches the controller and the forecasters
// but never the metrics.
#include "foresight/sim/sensing.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/sim/run.h"
#include "foresight/sim/scenario.h"
#include "mujoco_fixture.h"
#include "scenario_texts.h"

namespace foresight::sim {
namespace {

using ::testing::HasSubstr;

TEST(ObservationNoiseTest, NoNoiseChangesNothing) {
  const ObservationNoise none(0.0, 7);
  EXPECT_TRUE(none.empty());
  EXPECT_TRUE(none.Offsets(3).isZero(0.0));
  HumanPose pose;
  pose.p_WJ.setRandom();
  pose.X_WH.translation() = Eigen::Vector3d(1, 2, 3);
  const HumanPose before = pose;
  none.Apply(3, &pose);
  EXPECT_EQ(pose.p_WJ, before.p_WJ);
  EXPECT_EQ(pose.X_WH.matrix(), before.X_WH.matrix());
  EXPECT_THROW(ObservationNoise(-0.01, 1), std::invalid_argument);
  EXPECT_THROW(ObservationNoise(std::nan(""), 1), std::invalid_argument);
}

TEST(ObservationNoiseTest, OffsetsDependOnSeedAndKeyframeOnlyNotOnTheOrderOfRequests) {
  const ObservationNoise a(0.03, 11), b(0.03, 11), other_seed(0.03, 12);
  const Eigen::Matrix3Xd k5 = a.Offsets(5);
  (void)b.Offsets(9);  // another keyframe first
  EXPECT_EQ(b.Offsets(5), k5);
  EXPECT_EQ(a.Offsets(5), k5);  // and again
  EXPECT_NE(a.Offsets(6), k5);
  EXPECT_NE(other_seed.Offsets(5), k5);
  EXPECT_EQ(k5.cols(), kNumJoints);
}

TEST(ObservationNoiseTest, OffsetsHaveTheStatedSpreadAndNoBias) {
  const double sd = 0.04;
  const ObservationNoise noise(sd, 3);
  double sum = 0.0, sum_sq = 0.0;
  long n = 0;
  Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Matrix3Xd o = noise.Offsets(k);
    sum += o.sum();
    sum_sq += o.squaredNorm();
    cross += o * o.transpose();
    n += o.size();
  }
  // 192 000 draws: the standard error of the mean is sd / 438, of the sd about sd / 620.
  EXPECT_NEAR(sum / n, 0.0, 5.0 * sd / std::sqrt(static_cast<double>(n)));
  EXPECT_NEAR(std::sqrt(sum_sq / n), sd, 0.01 * sd);
  // Axes uncorrelated: off-diagonal correlations within 5 standard errors of 0.
  cross /= static_cast<double>(n / 3);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (i != j) {
        EXPECT_NEAR(cross(i, j) / (sd * sd), 0.0, 5.0 / std::sqrt(n / 3.0));
      }
    }
  }
}

TEST(ObservationNoiseTest, TheRootPoseMovesWithTheRootJoint) {
  const ObservationNoise noise(0.05, 4);
  HumanPose pose;
  pose.p_WJ.setRandom();
  pose.X_WH.translation() = Eigen::Vector3d(0.5, -0.2, 0.9);
  const HumanPose before = pose;
  noise.Apply(2, &pose);
  const Eigen::Matrix3Xd o = noise.Offsets(2);
  EXPECT_TRUE(pose.p_WJ.isApprox(before.p_WJ + o, 1e-15));
  EXPECT_TRUE(pose.X_WH.translation().isApprox(before.X_WH.translation() + o.col(0), 1e-15));
  EXPECT_EQ(pose.X_WH.linear(), before.X_WH.linear());
  // The root's offset alone is the same draw.
  EXPECT_EQ(noise.RootOffset(2), Eigen::Vector3d(o.col(0)));
  EXPECT_TRUE(ObservationNoise(0.0, 4).RootOffset(2).isZero(0.0));
}

using test_scenarios::kMinimal;

std::string ErrorOf(const std::string& text) {
  try {
    ParseScenario(text, "s.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(SensingScenarioTest, PositionNoiseIsReadCheckedAndDerivesZd) {
  const Scenario plain = ParseScenario(kMinimal, "s.yaml");
  const double default_zd = plain.controller.ssm.human_uncertainty;
  EXPECT_EQ(default_zd, 0.02);
  EXPECT_EQ(plain.sensing.position_noise, 0.0);

  const Scenario noisy =
      ParseScenario(std::string(kMinimal) + "sensing:\n  position_noise: 0.05\n", "s.yaml");
  EXPECT_EQ(noisy.sensing.position_noise, 0.05);
  EXPECT_FALSE(noisy.sensing.empty());
  EXPECT_DOUBLE_EQ(noisy.controller.ssm.human_uncertainty, 2.80 * 0.05);
  // Written back and read again: the same noise and the same (now explicit) Z_d.
  const Scenario back = ParseScenario(WriteScenarioYaml(noisy), "back.yaml");
  EXPECT_EQ(back.sensing.position_noise, 0.05);
  EXPECT_EQ(back.controller.ssm.human_uncertainty, noisy.controller.ssm.human_uncertainty);

  // A small noise never lowers Z_d below its default; a Z_d the scenario gives is kept.
  EXPECT_EQ(ParseScenario(std::string(kMinimal) + "sensing:\n  position_noise: 0.001\n", "s.yaml")
                .controller.ssm.human_uncertainty,
            default_zd);
  EXPECT_EQ(
      ParseScenario(std::string(kMinimal) + "sensing:\n  position_noise: 0.05\ncontroller:\n  "
                                            "human_uncertainty: 0.03\n",
                    "s.yaml")
          .controller.ssm.human_uncertainty,
      0.03);

  EXPECT_THAT(ErrorOf(std::string(kMinimal) + "sensing:\n  position_noise: 0.3\n"),
              HasSubstr("12:19: 'sensing.position_noise' = 0.3 is out of range; must be in "
                        "[0, 0.2] m"));
  EXPECT_THAT(ErrorOf(std::string(kMinimal) + "sensing:\n  position_noise: -0.01\n"),
              HasSubstr("'sensing.position_noise' = -0.01 is out of range"));
}

// vary.latency / dropout / position_noise: drawn inside their ranges from the seed (latency in
// whole 25 Hz frames), Z_d derived from each drawn noise unless given, and an undrawn scenario
// written and read back draws the same.
TEST(SensingScenarioTest, VaryDrawsTheSensingAndDerivesZdPerDraw) {
  const std::string text = std::string(kMinimal) +
                           "vary:\n  latency: [0.03, 0.13]\n  dropout: [0.1, 0.2]\n"
                           "  position_noise: [0.01, 0.04]\n";
  const Scenario s = ParseScenario(text, "s.yaml");
  ASSERT_TRUE(s.vary.latency && s.vary.dropout && s.vary.position_noise);
  EXPECT_TRUE(s.vary.derive_human_uncertainty);
  const Scenario back = ParseScenario(WriteScenarioYaml(s), "back.yaml");
  EXPECT_TRUE(back.vary.derive_human_uncertainty);
  std::set<double> latencies;
  bool noise_differs = false;
  double first_noise = -1.0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    Scenario a = s, b = back;
    a.seed = b.seed = seed;
    const Scenario d = DrawScenarioVariations(a);
    EXPECT_EQ(WriteScenarioYaml(DrawScenarioVariations(b)), WriteScenarioYaml(d)) << seed;
    const double frames = d.sensing.latency / 0.04;
    EXPECT_NEAR(frames, std::round(frames), 1e-9) << d.sensing.latency;
    EXPECT_GE(d.sensing.latency, 0.04 - 1e-12);  // 0.03 holds no frame: 1, 2 or 3 frames
    EXPECT_LE(d.sensing.latency, 0.12 + 1e-12);
    latencies.insert(std::round(frames));
    EXPECT_GE(d.sensing.dropout, 0.1);
    EXPECT_LE(d.sensing.dropout, 0.2);
    EXPECT_GE(d.sensing.position_noise, 0.01);
    EXPECT_LE(d.sensing.position_noise, 0.04);
    EXPECT_DOUBLE_EQ(d.controller.ssm.human_uncertainty,
                     std::max(0.02, 2.80 * d.sensing.position_noise));
    if (first_noise < 0.0) first_noise = d.sensing.position_noise;
    noise_differs |= d.sensing.position_noise != first_noise;
  }
  EXPECT_EQ(latencies, (std::set<double>{1, 2, 3}));
  EXPECT_TRUE(noise_differs);

  // A Z_d the scenario gives stays, whatever the noise drawn.
  Scenario given = ParseScenario(text + "controller:\n  human_uncertainty: 0.03\n", "s.yaml");
  EXPECT_FALSE(given.vary.derive_human_uncertainty);
  given.seed = 5;
  EXPECT_EQ(DrawScenarioVariations(given).controller.ssm.human_uncertainty, 0.03);

  EXPECT_THAT(ErrorOf(std::string(kMinimal) + "vary:\n  latency: [0.01, 0.03]\n"),
              HasSubstr("'vary.latency' = [0.01, 0.03] holds no multiple of 0.04 s"));
  EXPECT_THAT(ErrorOf(std::string(kMinimal) + "vary:\n  dropout: [0, 0.95]\n"),
              HasSubstr("'vary.dropout' = [0, 0.95] is out of range; must be within [0, 0.9]"));
  EXPECT_THAT(ErrorOf(std::string(kMinimal) + "vary:\n  position_noise: [0.3, 0.4]\n"),
              HasSubstr("'vary.position_noise' = [0.3, 0.4] is out of range"));
}

using test_scenarios::kShortRun;

// Column c of every data row of a CSV text.
std::vector<std::string> Column(const std::string& csv, int c) {
  std::vector<std::string> out;
  std::istringstream rows(csv);
  std::string line;
  std::getline(rows, line);
  while (std::getline(rows, line)) {
    std::istringstream fields(line);
    std::string f;
    for (int i = 0; i <= c && std::getline(fields, f, ','); ++i) {
    }
    out.push_back(f);
  }
  return out;
}

class SensingRunTest : public testing::MujocoTest {};

// Controller none: the robot moves the same with and without noise, so every true metric must
// be identical, while what the controller assessed (log.csv's d) and what the GP forecast from
// (its noisy root poses: predictions.csv) differ.
TEST_F(SensingRunTest, NoiseReachesTheControllerAndTheForecastNotTheMetrics) {
  const Scenario plain = ParseScenario(kShortRun, "short.yaml", foresight::testing::DataRoot());
  // The same Z_d in both (the noise would raise it, and with it ISO's S_p of the metrics).
  std::string noisy_text = std::string(kShortRun) + "sensing:\n  position_noise: 0.03\n";
  const std::string mode = "  mode: none\n";
  noisy_text.replace(noisy_text.find(mode), mode.size(), mode + "  human_uncertainty: 0.02\n");
  const Scenario noisy = ParseScenario(noisy_text, "short.yaml", foresight::testing::DataRoot());
  ASSERT_EQ(noisy.controller.ssm.human_uncertainty, plain.controller.ssm.human_uncertainty);
  RunOptions options;
  options.data_root = foresight::testing::DataRoot();
  options.no_video = true;
  const std::filesystem::path scratch = foresight::testing::ScratchDir();  // emptied per call
  auto run = [&](const Scenario& s, const char* name) {
    options.out_dir = scratch / name;
    const RunSummary summary = RunScenario(s, options);
    EXPECT_TRUE(summary.complete) << summary.error;
    return options.out_dir;
  };
  const auto a = run(plain, "plain"), b = run(noisy, "noisy");
  const nlohmann::json sa = foresight::testing::LoadJson(a / "summary.json");
  const nlohmann::json sb = foresight::testing::LoadJson(b / "summary.json");
  for (const char* key : {"d_min", "t_violation", "t_violation_moving", "t_unsafe", "n_contact",
                          "t_dmin", "hindsight_margin_min"}) {
    EXPECT_EQ(sa[key], sb[key]) << key;
  }
  // The forecast's truth is the same recording; its coverage and error differ (noisy roots).
  EXPECT_EQ(sa["prediction"]["horizons"]["0.4"]["num_updates"],
            sb["prediction"]["horizons"]["0.4"]["num_updates"]);
  EXPECT_NE(sa["prediction"]["horizons"]["0.4"]["mpjpe"],
            sb["prediction"]["horizons"]["0.4"]["mpjpe"]);
  const std::string log_a = ReadFile(a / "log.csv"), log_b = ReadFile(b / "log.csv");
  const std::vector<std::string> d_a = Column(log_a, 1), d_b = Column(log_b, 1);
  ASSERT_EQ(d_a.size(), d_b.size());
  int differ = 0;
  double max_shift = 0.0;
  for (size_t i = 0; i < d_a.size(); ++i) {
    differ += d_a[i] != d_b[i] ? 1 : 0;
    max_shift = std::max(max_shift, std::abs(std::stod(d_a[i]) - std::stod(d_b[i])));
  }
  EXPECT_GT(differ, static_cast<int>(d_a.size()) * 9 / 10);
  // The observed distance moves by at most the largest offset of a joint (about 4.5 sd for 96
  // draws per frame over 25 frames), never by more than the noise can explain.
  EXPECT_LT(max_shift, 6.0 * 0.03 * std::sqrt(3.0));
  EXPECT_GT(max_shift, 0.0);
  // The resolved scenario holds the noise; the same seed gives the same noisy log.
  const Scenario resolved = ReadScenario(b / "scenario.yaml", foresight::testing::DataRoot());
  EXPECT_EQ(resolved.sensing.position_noise, 0.03);
  EXPECT_EQ(ReadFile(run(noisy, "noisy2") / "log.csv"), log_b);
}

}  // namespace
}  // namespace foresight::sim
