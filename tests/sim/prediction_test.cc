// Tests src/sim/prediction.cc: the part regions of safety.md 3.2 against a hand calculation, the
// predicted separation against a closed form, the input window (no future frames), the model
// path resolution, and the GP predictor on real data: step 0 of its W occupancy is exactly the
// replayed keyframe pose, and the metrics are exact for a perfect and a displaced prediction.
#include "foresight/sim/prediction.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "common/test_util.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/model_file.h"

namespace foresight::sim {
namespace {

using ::testing::HasSubstr;

// H3.6M joint ids (separation.h): Hips 0, Neck 13, Head 14, LeftHand 19.
constexpr int kHips = 0, kNeck = 13, kHead = 14, kLeftHand = 19;

/// An occupancy with F steps: joint j at (j, 0, 0) + k * velocity_j, sigma given per joint.
Occupancy MakeOccupancy(int F, const Eigen::Matrix3Xd& velocity, const Eigen::Matrix3Xd& sigma) {
  Occupancy occ;
  for (int k = 0; k <= F; ++k) {
    Eigen::Matrix3Xd mean(3, kNumJoints);
    for (int j = 0; j < kNumJoints; ++j)
      mean.col(j) = Eigen::Vector3d(j, 0, 0) + k * velocity.col(j);
    occ.mean_p_HJ.push_back(mean);
    occ.sigma_p_HJ.push_back(k == 0 ? Eigen::Matrix3Xd::Zero(3, kNumJoints) : sigma);
    occ.cov_p_HJ.push_back(std::vector<Eigen::Matrix3d>(kNumJoints, Eigen::Matrix3d::Zero()));
  }
  return occ;
}

TEST(PredictionTest, RegionsFollowTheRadiusFormulaDisplacementAndPartOrder) {
  Eigen::Matrix3Xd velocity = Eigen::Matrix3Xd::Zero(3, kNumJoints);
  Eigen::Matrix3Xd sigma = Eigen::Matrix3Xd::Constant(3, kNumJoints, 0.01);
  sigma(1, kHips) = 0.05;  // the torso's larger end ball: Hips
  sigma(2, kNeck) = 0.03;
  sigma(0, kHead) = 0.04;     // head sphere
  velocity(2, kNeck) = 0.06;  // the neck moves 6 cm per step, the hips not
  velocity(0, kLeftHand) = -0.02;
  velocity(1, kLeftHand) = 0.02;
  const Occupancy occ = MakeOccupancy(3, velocity, sigma);
  PredictedRegionOptions options;
  options.kappa = 2.0;
  options.human_uncertainty = 0.03;
  const auto regions = CalcPredictedRegions(occ, options);
  ASSERT_EQ(regions.size(), 3u);
  ASSERT_EQ(regions[0].size(), static_cast<size_t>(kNumHumanParts));
  const HumanBodyOptions body;
  // Torso (part 1): Hips -> Neck, radius max(2 * 0.05, 2 * 0.03) + 0.22 + 0.03 + 0.06 / 2.
  for (int k = 1; k <= 3; ++k) {
    const Capsule& torso = regions[k - 1][static_cast<int>(HumanPart::kTorso)];
    EXPECT_EQ(torso.p0, Eigen::Vector3d(kHips, 0, 0));
    EXPECT_EQ(torso.p1, Eigen::Vector3d(kNeck, 0, 0.06 * k));
    EXPECT_NEAR(torso.radius, 0.10 + body.torso_radius + 0.03 + 0.03, 1e-15);
    // Tapered: each end ball has its own joint's radius (separation.h).
    EXPECT_NEAR(torso.radius0(), 0.10 + body.torso_radius + 0.03 + 0.03, 1e-15);
    EXPECT_NEAR(torso.radius1(), 0.06 + body.torso_radius + 0.03 + 0.03, 1e-15);
  }
  // Head (part 0): a sphere on Head, 2 * 0.04 + 0.12 + 0.03, no motion.
  const Capsule& head = regions[1][static_cast<int>(HumanPart::kHead)];
  EXPECT_EQ(head.p0, head.p1);
  EXPECT_EQ(head.p0, Eigen::Vector3d(kHead, 0, 0));
  EXPECT_NEAR(head.radius, 0.08 + body.head_radius + 0.03, 1e-15);
  EXPECT_FALSE(head.tapered());
  // Left hand (part 4): sphere, moving |(-0.02, 0.02, 0)| per step.
  const Capsule& hand = regions[2][static_cast<int>(HumanPart::kLeftHand)];
  EXPECT_NEAR((hand.p0 - Eigen::Vector3d(kLeftHand - 0.06, 0.06, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(hand.radius, 0.02 + body.hand_radius + 0.03 + 0.5 * std::sqrt(2) * 0.02, 1e-15);
  // Every part uses its table joints, in HumanPart order.
  const auto table = HumanPartTable();
  for (int p = 0; p < kNumHumanParts; ++p) {
    EXPECT_EQ(regions[0][p].p0, occ.mean_p_HJ[1].col(table[p].joint_from));
    EXPECT_EQ(regions[0][p].p1, occ.mean_p_HJ[1].col(table[p].joint_to));
    EXPECT_GE(regions[0][p].radius,
              HumanPartRadius(table[p].part, body) + options.human_uncertainty);
  }
}

TEST(PredictionTest, LastStepUsesThePreviousDisplacement) {
  // An accelerating neck: displacement k -> k + 1 is 0.01 (k + 1); step F = 2 uses 1 -> 2.
  Occupancy occ = MakeOccupancy(2, Eigen::Matrix3Xd::Zero(3, kNumJoints),
                                Eigen::Matrix3Xd::Zero(3, kNumJoints));
  occ.mean_p_HJ[1](2, kNeck) += 0.01;
  occ.mean_p_HJ[2](2, kNeck) += 0.03;
  PredictedRegionOptions options;
  options.human_uncertainty = 0.0;
  const auto regions = CalcPredictedRegions(occ, options);
  const int torso = static_cast<int>(HumanPart::kTorso);
  EXPECT_NEAR(regions[0][torso].radius, 0.22 + 0.5 * 0.02, 1e-15);
  EXPECT_NEAR(regions[1][torso].radius, 0.22 + 0.5 * 0.02, 1e-15);
}

TEST(PredictionTest, RegionsRejectBadInput) {
  const Occupancy occ = MakeOccupancy(2, Eigen::Matrix3Xd::Zero(3, kNumJoints),
                                      Eigen::Matrix3Xd::Zero(3, kNumJoints));
  PredictedRegionOptions bad;
  bad.kappa = 0.0;
  EXPECT_THROW(CalcPredictedRegions(occ, bad), std::invalid_argument);
  Occupancy only_now = occ;
  only_now.mean_p_HJ.resize(1);
  only_now.sigma_p_HJ.resize(1);
  EXPECT_THROW(CalcPredictedRegions(only_now, {}), std::invalid_argument);
  Occupancy few_joints = occ;
  few_joints.mean_p_HJ[1].resize(3, 17);
  EXPECT_THROW(CalcPredictedRegions(few_joints, {}), std::invalid_argument);
}

TEST(PredictionTest, PredictedSeparationIsTheMinimumOverStepsAndPairs) {
  const std::vector<Capsule> robot = {{{0, 0, 1}, {0, 0, 2}, 0.1}, {{5, 5, 5}, {5, 5, 6}, 0.1}};
  // Step 1: a sphere 1 m from the first robot axis; step 2: 0.5 m from it (radius 0.2).
  const std::vector<std::vector<Capsule>> regions = {{{{1, 0, 1.5}, {1, 0, 1.5}, 0.2}},
                                                     {{{0.5, 0, 1.5}, {0.5, 0, 1.5}, 0.2}}};
  EXPECT_NEAR(CalcPredictedSeparation(robot, regions), 0.5 - 0.1 - 0.2, 1e-15);
  EXPECT_TRUE(std::isinf(CalcPredictedSeparation(robot, {})));
  EXPECT_TRUE(std::isinf(CalcPredictedSeparation({}, regions)));
}

TEST(PredictionTest, ContainedCapsulesAreDroppedAndTheUnionKept) {
  const Capsule big{{0, 0, 0}, {0, 0, 1}, 0.5};
  const Capsule inside{{0.1, 0, 0.2}, {0, 0.1, 0.9}, 0.3};       // ends 0.1 off the axis
  const Capsule sticking_out{{0, 0, 0.5}, {0.3, 0, 0.5}, 0.25};  // 0.3 + 0.25 > 0.5
  const Capsule far{{3, 0, 0}, {3, 0, 0}, 0.1};
  const std::vector<Capsule> all = {inside, big, sticking_out, far, big};
  const std::vector<Capsule> kept = RemoveContainedCapsules(all);
  ASSERT_EQ(kept.size(), 3u);  // big (first copy), sticking_out, far
  EXPECT_EQ(kept[0].radius, 0.5);
  EXPECT_EQ(kept[1].p1, sticking_out.p1);
  EXPECT_EQ(kept[2].p0, far.p0);
  // The boundary case: an end ball touching B's surface from inside is contained.
  const Capsule touching{{0.2, 0, 0.5}, {0.2, 0, 0.5}, 0.3};
  EXPECT_EQ(RemoveContainedCapsules(std::vector<Capsule>{touching, big}).size(), 1u);
  EXPECT_TRUE(RemoveContainedCapsules({}).empty());
}

TEST(PredictionTest, InputWindowTakesPastFramesAndRepeatsTheFirst) {
  Motion motion;
  motion.values.resize(99, 30);
  for (int f = 0; f < 30; ++f) motion.values.col(f).setConstant(f);
  auto frames = [&](int start, int k, int H) {
    const Eigen::MatrixXd w = BuildInputWindow(motion, start, k, H);
    EXPECT_EQ(w.rows(), 99);
    std::vector<int> out;
    for (int i = 0; i < w.cols(); ++i) out.push_back(static_cast<int>(w(5, i)));
    return out;
  };
  EXPECT_EQ(frames(0, 0, 4), (std::vector<int>{0, 0, 0, 0}));
  EXPECT_EQ(frames(0, 5, 4), (std::vector<int>{4, 6, 8, 10}));
  // Frames before start_frame are used when they exist (same parity, 25 Hz).
  EXPECT_EQ(frames(7, 0, 4), (std::vector<int>{1, 3, 5, 7}));
  EXPECT_EQ(frames(3, 1, 5), (std::vector<int>{1, 1, 1, 3, 5}));
  EXPECT_THROW(BuildInputWindow(motion, 0, 15, 4), std::invalid_argument);  // frame 30
  EXPECT_THROW(BuildInputWindow(motion, 0, -1, 4), std::invalid_argument);
}

TEST(PredictionTest, ModelPathResolution) {
  EXPECT_EQ(ResolveModelPath("", "s.yaml"), DefaultModelPath());
  EXPECT_TRUE(std::filesystem::is_regular_file(DefaultModelPath()));
  // Relative to the source tree when not found from the current directory (the test runs in
  // the build tree).
  const auto relative = ResolveModelPath("models/p1_6d.fsgp", "s.yaml");
  EXPECT_TRUE(std::filesystem::equivalent(relative, DefaultModelPath()));
  const auto absolute = ResolveModelPath(DefaultModelPath().string(), "s.yaml");
  EXPECT_EQ(absolute, DefaultModelPath());
  EXPECT_THAT([] { ResolveModelPath("models/nope.fsgp", "dir/s.yaml"); },
              ::testing::ThrowsMessage<InputError>(
                  HasSubstr("dir/s.yaml: predictor.model 'models/nope.fsgp' not found")));
}

TEST(PredictionTest, SeedsAreDeterministicAndDistinct) {
  EXPECT_EQ(PredictionSeed(1, 7), PredictionSeed(1, 7));
  EXPECT_NE(PredictionSeed(1, 7), PredictionSeed(1, 8));
  EXPECT_NE(PredictionSeed(1, 7), PredictionSeed(2, 7));
}

class GpPredictionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new PredictorModel(LoadPredictorModel(DefaultModelPath()));
  }
  static void TearDownTestSuite() {
    delete model_;
    model_ = nullptr;
  }
  static PredictorModel* model_;
};
PredictorModel* GpPredictionTest::model_ = nullptr;

TEST_F(GpPredictionTest, StepZeroIsTheReplayedKeyframeInW) {
  // S9 walking with the recording's root motion, placed and turned in W: the occupancy's step 0
  // is the FK of the observed frame mapped by X_WH, i.e. exactly the replay's keyframe pose.
  const Motion motion = ReadMotion(foresight::testing::DataRoot(), {"S9", "walking", 1});
  ReplayOptions replay_options;
  replay_options.position = Eigen::Vector3d(2.0, 0.5, 0.0);
  replay_options.yaw = 2.5;
  replay_options.apply_root_motion = true;
  const int start_frame = 101;
  const HumanReplay replay(motion, start_frame, 2.5, replay_options);
  PredictorOptions options;
  options.samples = 16;
  const HumanPredictor predictor(MotionPredictor(*model_), options);
  HumanPose pose;
  for (int k : {0, 3, 20}) {
    SCOPED_TRACE(k);
    const PredictionUpdate u = predictor.Update(motion, start_frame, replay, k, 5);
    EXPECT_EQ(u.keyframe, k);
    EXPECT_NEAR(u.t_observed, 0.04 * k, 1e-12);
    EXPECT_GT(u.latency_ms, 0.0);
    ASSERT_EQ(u.occupancy_W.num_steps(), 50);
    ASSERT_EQ(u.regions.size(), 50u);
    replay.CalcKeyframePose(k, &pose);
    EXPECT_LT((u.occupancy_W.mean_p_HJ[0] - pose.p_WJ).cwiseAbs().maxCoeff(), 1e-9);
    // The same seed gives the same prediction.
    const PredictionUpdate again = predictor.Update(motion, start_frame, replay, k, 5);
    EXPECT_EQ(again.occupancy_W.mean_p_HJ[50], u.occupancy_W.mean_p_HJ[50]);
    // A walking person's mean root moves on (about 1 m/s in S9 walking): the mean hips after
    // 1 s are well away from the observed ones when the root motion had 5 intervals to go by.
    if (k >= 5) {
      const double moved = (u.occupancy_W.mean_p_HJ[25].col(0) - pose.p_WJ.col(0)).norm();
      EXPECT_GT(moved, 0.5);
      EXPECT_LT(moved, 2.5);
    }
  }
  // Frozen root: step k's mean hips stay at the observed hips' horizontal position up to the
  // predicted hips offset in H, which is 0 (root rotation identity, hips at the root).
  options.root_motion = false;
  const HumanPredictor frozen(MotionPredictor(*model_), options);
  const PredictionUpdate u = frozen.Update(motion, start_frame, replay, 20, 5);
  replay.CalcKeyframePose(20, &pose);
  EXPECT_LT((u.occupancy_W.mean_p_HJ[25].col(0) - pose.p_WJ.col(0)).norm(), 1e-9);
}

TEST_F(GpPredictionTest, MetricsAreExactForPerfectAndDisplacedPredictions) {
  const Motion motion = ReadMotion(foresight::testing::DataRoot(), {"S9", "directions", 1});
  const double duration = 1.2;
  const HumanReplay replay(motion, 0, duration, {});
  PredictorOptions options;
  options.kappa = 2.0;
  // Perfect predictions with sigma 0.01 at keyframes 0 and 10; displaced by 5 cm at keyframe 5.
  auto make = [&](int keyframe, double offset) {
    PredictionUpdate u;
    u.keyframe = keyframe;
    u.t_observed = 0.04 * keyframe;
    u.latency_ms = 1.0 + keyframe;
    HumanPose pose;
    for (int k = 0; k <= 50; ++k) {
      replay.CalcKeyframePose(std::min(keyframe + k, replay.num_keyframes() - 1), &pose);
      Eigen::Matrix3Xd mean = pose.p_WJ;
      mean.row(0).array() += offset;
      u.occupancy_W.mean_p_HJ.push_back(mean);
      u.occupancy_W.sigma_p_HJ.push_back(Eigen::Matrix3Xd::Constant(3, kNumJoints, 0.01));
      u.occupancy_W.cov_p_HJ.push_back(
          std::vector<Eigen::Matrix3d>(kNumJoints, 1e-4 * Eigen::Matrix3d::Identity()));
    }
    PredictedRegionOptions regions;
    regions.kappa = options.kappa;
    u.regions = CalcPredictedRegions(u.occupancy_W, regions);
    return u;
  };
  PredictionMetrics metrics(options, "m.fsgp", duration);
  metrics.Add(make(0, 0.0), replay, 0.0);
  metrics.Add(make(5, 0.05), replay, 0.28);
  metrics.Add(make(10, 0.0), replay, 0.48);
  const PredictionSummary s = metrics.Summary();
  EXPECT_EQ(s.num_updates, 3);
  EXPECT_EQ(s.model, "m.fsgp");
  EXPECT_NEAR(s.latency_ms_mean, (1.0 + 6.0 + 11.0) / 3, 1e-12);
  EXPECT_EQ(s.latency_ms_median, 6.0);
  EXPECT_EQ(s.latency_ms_max, 11.0);
  ASSERT_EQ(s.horizons.size(), 3u);
  // 0.4 s: all three updates lie inside 1.2 s (0.4 + 0.4 = 0.8): the displaced one (5 cm > 2 *
  // 0.01) covers nothing.
  EXPECT_EQ(s.horizons[0].step, 10);
  EXPECT_EQ(s.horizons[0].num_updates, 3);
  EXPECT_NEAR(s.horizons[0].coverage, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.horizons[0].mpjpe, 0.05 / 3, 1e-12);
  EXPECT_GT(s.horizons[0].region_radius_mean, 0.02);
  // 1.0 s: updates at 0 and 0.2 s (1.0, 1.2 <= 1.2), not the one at 0.4 s.
  EXPECT_EQ(s.horizons[1].num_updates, 2);
  EXPECT_NEAR(s.horizons[1].coverage, 0.5, 1e-12);
  EXPECT_NEAR(s.horizons[1].mpjpe, 0.025, 1e-12);
  // 2.0 s: none inside the run: no numbers in the JSON.
  EXPECT_EQ(s.horizons[2].num_updates, 0);
  const nlohmann::json j = s.ToJson();
  EXPECT_TRUE(j["horizons"]["2.0"]["coverage"].is_null());
  EXPECT_NEAR(j["horizons"]["0.4"]["coverage"].get<double>(), 2.0 / 3.0, 1e-12);
  EXPECT_EQ(j["num_updates"], 3);

  // predictions.csv: the same numbers per update, empty past the run's end.
  const std::string csv = metrics.FormatCsv();
  std::vector<std::string> lines;
  for (std::size_t at = 0, end; (end = csv.find('\n', at)) != std::string::npos; at = end + 1) {
    lines.push_back(csv.substr(at, end - at));
  }
  ASSERT_EQ(lines.size(), 4u) << csv;
  EXPECT_EQ(lines[0],
            "t,t_observed,latency_ms,coverage_0.4,mpjpe_0.4,radius_0.4,coverage_1.0,mpjpe_1.0,"
            "radius_1.0,coverage_2.0,mpjpe_2.0,radius_2.0");
  EXPECT_THAT(lines[1], ::testing::StartsWith("0.000,0.000,1.000,1,0,"));
  EXPECT_THAT(lines[2], ::testing::StartsWith("0.280,0.200,6.000,0,0.05,"));
  EXPECT_THAT(lines[2], ::testing::EndsWith(",,,"));  // 1.2 s < 0.2 + 2 s
  EXPECT_THAT(lines[3], ::testing::MatchesRegex("0.480,0.400,11.000,1,0,[0-9.]+,,,,,,"));
  // The 0.4 s radius column averages to the summary's mean region radius.
  double radius_sum = 0.0;
  for (int row = 1; row <= 3; ++row) {
    std::vector<std::string> fields;
    std::stringstream ss(lines[row]);
    for (std::string f; std::getline(ss, f, ',');) fields.push_back(f);
    radius_sum += std::stod(fields.at(5));
  }
  EXPECT_NEAR(radius_sum / 3, s.horizons[0].region_radius_mean, 1e-5);
}

// A joint without spread (a frozen root's hips and upper legs: where the forecast puts them) is
// inside any sphere; counted, it would lift the coverage of the joints that move.
TEST_F(GpPredictionTest, JointsWithoutSpreadAreNotCountedInTheCoverage) {
  const Motion motion = ReadMotion(foresight::testing::DataRoot(), {"S9", "directions", 1});
  const HumanReplay replay(motion, 0, 1.2, {});
  PredictorOptions options;
  options.kappa = 2.0;
  PredictionUpdate u;
  u.keyframe = 0;
  HumanPose pose;
  for (int k = 0; k <= 50; ++k) {
    replay.CalcKeyframePose(std::min(k, replay.num_keyframes() - 1), &pose);
    Eigen::Matrix3Xd mean = pose.p_WJ;
    Eigen::Matrix3Xd sigma = Eigen::Matrix3Xd::Constant(3, kNumJoints, 0.01);
    mean.row(0).array() += 0.05;  // 5 cm > 2 x 0.01: outside
    for (int j : {0, 1, 6}) {     // exact and without spread
      mean.col(j) = pose.p_WJ.col(j);
      sigma.col(j).setZero();
    }
    u.occupancy_W.mean_p_HJ.push_back(mean);
    u.occupancy_W.sigma_p_HJ.push_back(sigma);
    u.occupancy_W.cov_p_HJ.push_back(
        std::vector<Eigen::Matrix3d>(kNumJoints, 1e-4 * Eigen::Matrix3d::Identity()));
  }
  PredictedRegionOptions regions;
  regions.kappa = options.kappa;
  u.regions = CalcPredictedRegions(u.occupancy_W, regions);
  PredictionMetrics metrics(options, "m.fsgp", 1.2);
  metrics.Add(u, replay, 0.0);
  const PredictionSummary s = metrics.Summary();
  ASSERT_EQ(s.horizons[0].num_updates, 1);
  EXPECT_EQ(s.horizons[0].coverage, 0.0);                       // not 3 / 17
  EXPECT_NEAR(s.horizons[0].mpjpe, 0.05 * 14.0 / 17.0, 1e-12);  // the error is over all 17
  EXPECT_THAT(metrics.FormatCsv(), ::testing::HasSubstr("\n0.000,0.000,0.000,0,"));
}

TEST(PredictionSummaryTest, NoForecasterHasNoNumbers) {
  const nlohmann::json j = PredictionSummary{}.ToJson();
  EXPECT_EQ(j["forecaster"], "none");
  EXPECT_FALSE(j.contains("num_updates"));
  EXPECT_FALSE(j.contains("horizons"));
  EXPECT_FALSE(j.contains("latency_ms"));
}

}  // namespace
}  // namespace foresight::sim
