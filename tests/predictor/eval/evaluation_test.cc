// Tests predictor/src/eval: the zero-velocity baseline against the check values of
// evaluation.md 7.4 and 7.5, the fast FK against the library's, metrics.json of a tiny P1 run,
// and determinism (seed, thread count).
#include "foresight/predictor/evaluation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "common/random_model.h"
#include "common/test_util.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/forecast.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {
namespace {

const MotionSet& S9() {
  static const MotionSet set = LoadMotions(testing::DataRoot(), std::vector<std::string>{"S9"});
  return set;
}

TEST(EvaluationTest, FastKinematicsMatchesTheLibrary) {
  const Motion& m = S9().motions.at(0);
  const Eigen::MatrixXd features = EncodeFeatures(Representation::kSixD, m.values.leftCols(7));
  std::vector<Eigen::MatrixXd> samples = {features, features.rightCols(7).leftCols(7)};
  samples[1].array() += 0.05;  // off the manifold: Gram-Schmidt must agree too
  const PositionSamples p = FeaturesToPositions(Representation::kSixD, samples);
  KinematicsData data(H36mSkeleton());
  const auto kept = KeptJoints();
  for (int n = 0; n < 2; ++n) {
    for (int t = 0; t < 7; ++t) {
      const Eigen::Matrix3Xd& q = CalcJointPositionsFromFeatures(
          H36mSkeleton(), Representation::kSixD, samples[n].col(t), &data);
      for (int j = 0; j < 16; ++j) {
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(p(n, t, j, c), q(c, kept[j]), 1e-12);
      }
    }
  }
}

TEST(EvaluationTest, GpKeptPositionsMatchTheFeaturePath) {
  const auto predictor = std::make_shared<const MotionPredictor>(testing::MakeRandomModel(12, 50));
  const Eigen::MatrixXd past = S9().motions.at(0).values.middleCols(100, 12);
  for (const SamplingMode mode : {SamplingMode::kCoherent, SamplingMode::kIndependent}) {
    const GpForecaster gp(predictor, mode);
    // The override samples positions directly; the feature path is FK of SampleFutures.
    const PositionSamples fast = gp.SampleKeptPositions(past, 50, 9, 5, 4);
    const PositionSamples slow =
        FeaturesToPositions(gp.representation(), gp.SampleFutures(past, 50, 9, 5));
    ASSERT_EQ(fast.size(), slow.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < fast.size(); ++i) {
      worst = std::max(worst, std::abs(fast.data()[i] - slow.data()[i]));
    }
    EXPECT_LT(worst, 1e-12) << SamplingModeToString(mode);
  }
  // The base class's blocks: any batch size gives well-formed positions of the same shape.
  const ZeroVelocityForecaster zero(Representation::kSixD);
  const PositionSamples z = zero.SampleKeptPositions(past, 50, 3, 1, 2);
  EXPECT_EQ(z.num_samples(), 3);
  EXPECT_EQ(z(2, 49, 5, 1), z(0, 0, 5, 1));  // zero velocity: every frame the last observed
}

TEST(EvaluationTest, ConstantVelocityExtrapolatesFeatures) {
  const Motion& m = S9().motions.at(0);
  const ConstantVelocityForecaster cv(Representation::kExpmap);
  const auto out = cv.SampleFutures(m.values.middleCols(100, 12), 3, 1, 0);
  const Eigen::MatrixXd f = EncodeFeatures(Representation::kExpmap, m.values.middleCols(110, 2));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].col(2).isApprox(f.col(1) + 3 * (f.col(1) - f.col(0)), 1e-14));
}

// evaluation.md 7.4: zero velocity on the 256-window selection of every evaluable S5 action.
TEST(EvaluationTest, ZeroVelocityReproducesTheP2Table) {
  const MotionSet s5 = LoadMotions(testing::DataRoot(), std::vector<std::string>{"S5"});
  const TestWindowSelection selection = SelectP2TestWindows(s5);
  ASSERT_EQ(selection.num_windows(), 2816);
  const ForecasterList methods = {std::make_shared<ZeroVelocityForecaster>(Representation::kSixD)};
  EvaluationOptions options;
  options.num_samples = 50;
  const P2Result r = EvaluateP2(methods, s5, selection, options);
  const MeanAngleErrorSummary& s = r.methods.at(0).summary;
  ASSERT_EQ(s.actions.size(), 11u);
  const std::map<std::string, std::vector<double>> table = {
      {"walking", {0.43, 0.78, 1.23, 1.34, 1.50, 1.56, 1.58, 1.55}},
      {"eating", {0.28, 0.53, 0.89, 1.03, 1.18, 1.33, 1.44, 1.49}},
      {"greeting", {0.54, 0.91, 1.41, 1.59, 1.81, 2.01, 2.16, 2.23}},
      {"posing", {0.40, 0.74, 1.20, 1.40, 1.72, 2.00, 2.29, 2.44}},
      {"walkingtogether", {0.37, 0.66, 1.02, 1.15, 1.32, 1.39, 1.41, 1.43}},
  };
  for (std::size_t a = 0; a < s.actions.size(); ++a) {
    EXPECT_EQ(s.num_windows[a], 256);
    const auto it = table.find(s.actions[a]);
    if (it == table.end()) continue;
    const Eigen::VectorXd at = MeanAngleErrorSummary::AtReportFrames(s.action_mean[a]);
    for (int i = 0; i < 8; ++i) EXPECT_NEAR(at[i], it->second[i], 0.005 + 1e-9) << it->first;
  }
  const std::vector<double> mean11 = {0.40, 0.70, 1.10, 1.23, 1.44, 1.60, 1.74, 1.81};
  const Eigen::VectorXd at = MeanAngleErrorSummary::AtReportFrames(s.table_mean);
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(at[i], mean11[i], 0.005 + 1e-9) << "11-action mean";
}

// evaluation.md 7.5: zero-velocity ADE/FDE on the P1 windows. The check values there were
// computed on 2214 windows (with S11/sittingdown_2, gone from this copy); this copy has 2137, so
// the library's numbers are compared with the same numbers computed here window by window (FK
// of the archive frames, the last observed frame repeated) and pinned to this copy's values
// (kZeroVelocityP1 below); the published ones agree only to a few percent.
TEST(EvaluationTest, ZeroVelocityP1AdeFdeMatchAnIndependentCalculation) {
  const MotionSet test = LoadMotions(testing::DataRoot(), TestSubjects(Protocol::kP1));
  const TestWindowSelection selection = SelectP1TestWindows(test);
  ASSERT_EQ(selection.num_windows(), 2137);
  const ForecasterList methods = {std::make_shared<ZeroVelocityForecaster>(Representation::kSixD)};
  const P1Result r = EvaluateP1(methods, test, selection, EvaluationOptions{});
  const ProbabilisticWindowMetrics& m = r.methods.at(0).summary.all.mean;
  ASSERT_EQ(m.trajectory.size(), 2u);
  ASSERT_EQ(m.trajectory_upsampled.size(), 2u);

  // The same numbers by hand: per window, the distance of every future frame's 48 kept-joint
  // coordinates from the last observed frame's; ADE its mean over the horizon (over the x2
  // upsampled truth for the upsampled ADE), FDE its value at the horizon; means over windows.
  const int H = selection.window.num_input_frames, F = selection.window.num_output_frames;
  ASSERT_EQ(F, 50);
  const std::array<int, 2> horizons = {25, 50};
  std::array<double, 2> ade{}, ade_up{}, fde{};
  for (const WindowRef& ref : selection.windows) {
    const Eigen::MatrixXd& values = test.motions.at(ref.sequence).values;
    // The last observed frame as a sample: its 6D features decoded (Gram-Schmidt makes the
    // archive's not quite orthonormal exp-map matrices orthonormal: ~1e-8 m from its FK).
    const PositionSamples last = FeaturesToPositions(
        Representation::kSixD,
        {EncodeFeatures(Representation::kSixD, values.middleCols(ref.start + H - 1, 1))});
    const PositionTrajectory truth = TruePositions(values.middleCols(ref.start + H, F));
    Eigen::RowVectorXd x(3 * kNumKeptPositions);
    Eigen::MatrixXd y(F, 3 * kNumKeptPositions);
    for (int j = 0; j < kNumKeptPositions; ++j) {
      for (int c = 0; c < 3; ++c) {
        x(3 * j + c) = last(0, 0, j, c);
        for (int t = 0; t < F; ++t) y(t, 3 * j + c) = truth(t, j, c);
      }
    }
    for (int h = 0; h < 2; ++h) {
      const int n = horizons[h];
      const Eigen::VectorXd d = (y.topRows(n).rowwise() - x).rowwise().norm();
      ade[h] += d.mean();
      fde[h] += d(n - 1);
      const Eigen::MatrixXd up = UpsampleTrajectory(y.topRows(n));
      ade_up[h] += (up.rowwise() - x).rowwise().norm().mean();
    }
  }
  const double num_windows = selection.num_windows();
  for (int h = 0; h < 2; ++h) {
    SCOPED_TRACE(horizons[h]);
    EXPECT_NEAR(m.trajectory[h].ade, ade[h] / num_windows, 1e-9);
    EXPECT_NEAR(m.trajectory[h].fde, fde[h] / num_windows, 1e-9);
    EXPECT_NEAR(m.trajectory_upsampled[h].ade, ade_up[h] / num_windows, 1e-9);
    EXPECT_EQ(m.trajectory_upsampled[h].fde, m.trajectory[h].fde);
    EXPECT_EQ(m.trajectory[h].apd, 0.0);  // one sample
  }
  // This copy's values (computed once with the library and the calculation above): 1 s ADE, its
  // upsampled form, FDE, then the same at 2 s [m].
  const double kZeroVelocityP1[2][3] = {{0.357177, 0.358345, 0.502971},
                                        {0.458587, 0.459296, 0.627065}};
  for (int h = 0; h < 2; ++h) {
    EXPECT_NEAR(m.trajectory[h].ade, kZeroVelocityP1[h][0], 1e-6) << horizons[h];
    EXPECT_NEAR(m.trajectory_upsampled[h].ade, kZeroVelocityP1[h][1], 1e-6) << horizons[h];
    EXPECT_NEAR(m.trajectory[h].fde, kZeroVelocityP1[h][2], 1e-6) << horizons[h];
  }
  // And the published check values (2214 windows) within a few percent.
  EXPECT_NEAR(m.trajectory[0].ade, 0.3613, 0.03 * 0.3613);
  EXPECT_NEAR(m.trajectory[1].fde, 0.6421, 0.03 * 0.6421);
  std::printf(
      "zero velocity on %d windows: 1 s ADE %.6f (up %.6f) FDE %.6f; 2 s ADE %.6f (up "
      "%.6f) FDE %.6f\n",
      selection.num_windows(), m.trajectory[0].ade, m.trajectory_upsampled[0].ade,
      m.trajectory[0].fde, m.trajectory[1].ade, m.trajectory_upsampled[1].ade, m.trajectory[1].fde);
}

class TinyP1Test : public ::testing::Test {
 protected:
  static std::string Run(int threads, std::uint64_t seed) {
    static const auto predictor =
        std::make_shared<const MotionPredictor>(testing::MakeRandomModel(12, 50));
    static const TestWindowSelection selection = SelectP1TestWindows(S9());
    EvaluationOptions options;
    options.num_samples = 24;
    options.num_stochastic_samples = 10;
    options.sample_batch = 10;  // three batches, the last one short
    options.max_windows = 5;
    options.num_threads = threads;
    options.seed = seed;
    const P1Result r = EvaluateP1(MakeP1Forecasters(predictor), S9(), selection, options);
    EvaluationRunInfo info;
    info.protocol = "p1";
    info.options = options;
    nlohmann::json j = nlohmann::json::parse(P1ResultToJson(r, info));
    j.erase("wall_seconds");
    j["configuration"].erase("num_threads");
    return j.dump();
  }
};

void ExpectFiniteCurve(const nlohmann::json& c, std::size_t size, const std::string& what) {
  ASSERT_TRUE(c.is_array()) << what;
  EXPECT_EQ(c.size(), size) << what;
  for (const auto& v : c) EXPECT_TRUE(v.is_number() && std::isfinite(v.get<double>())) << what;
}

TEST_F(TinyP1Test, MetricsJsonHasTheDocumentedFields) {
  const nlohmann::json j = nlohmann::json::parse(Run(2, 3));
  EXPECT_EQ(j["selection"]["num_windows"], 5);
  EXPECT_EQ(j["configuration"]["num_samples"], 24);
  const std::vector<std::string> names = {"gp_coherent", "gp_independent", "zero_velocity",
                                          "constant_velocity"};
  EXPECT_EQ(j["method_order"].get<std::vector<std::string>>(), names);
  for (const auto& name : names) {
    const auto& o = j["methods"][name]["overall"];
    EXPECT_EQ(o["num_windows"], 5) << name;
    ExpectFiniteCurve(o["crps"]["joints16"], 50, name + " crps16");
    ExpectFiniteCurve(o["crps"]["joints32"], 50, name + " crps32");
    for (const std::string h : {"1.00s", "2.00s"}) {
      for (const std::string k : {"raw", "upsampled"}) {
        for (const std::string m : {"ade", "fde", "apd"}) {
          EXPECT_TRUE(std::isfinite(o["trajectory"][h][k][m].get<double>())) << name << h << m;
        }
      }
    }
    EXPECT_FALSE(j["methods"][name]["per_action"].empty());
    if (name.rfind("gp_", 0) == 0) {
      ExpectFiniteCurve(o["kde_nll"]["sum16"], 50, name + " nll16");
      ExpectFiniteCurve(o["kde_nll"]["sum14"], 50, name + " nll14");
      for (const std::string l : {"50", "80", "95"}) {
        ExpectFiniteCurve(o["coverage"][l]["joints16"], 50, name + " coverage");
        // Hips always covered: 16-joint coverage >= 14-joint share scaled by 14/16.
        EXPECT_GE(o["coverage"][l]["mean16"].get<double>() + 1e-12,
                  14.0 / 16.0 * o["coverage"][l]["mean14"].get<double>() + 2.0 / 16.0);
      }
      EXPECT_GT(o["trajectory"]["1.00s"]["raw"]["apd"].get<double>(), 0.0);
    } else {
      EXPECT_FALSE(o.contains("kde_nll"));
      EXPECT_EQ(o["trajectory"]["1.00s"]["raw"]["apd"].get<double>(), 0.0);
    }
  }
}

TEST_F(TinyP1Test, SameResultsForOneAndTwoThreads) { EXPECT_EQ(Run(1, 5), Run(2, 5)); }

TEST_F(TinyP1Test, DeterministicForASeed) {
  const std::string a = Run(2, 11);
  EXPECT_EQ(a, Run(2, 11));
  EXPECT_NE(a, Run(2, 12));
}

TEST(EvaluationTest, TinyP2RunAndEfficiency) {
  const auto predictor = std::make_shared<const MotionPredictor>(testing::MakeRandomModel(50, 25));
  const MotionSet s5 = LoadMotions(testing::DataRoot(), std::vector<std::string>{"S5"});
  const TestWindowSelection selection = SelectP2TestWindows(s5);
  EvaluationOptions options;
  options.num_samples = 8;
  options.num_stochastic_samples = 8;
  options.max_windows = 2;
  const P2Result r = EvaluateP2(MakeP2Forecasters(predictor), s5, selection, options);
  EXPECT_EQ(r.selection.num_windows, 22);
  for (const auto& m : r.methods) {
    EXPECT_EQ(m.summary.actions.size(), 11u);
    for (int t = 0; t < 25; ++t) EXPECT_TRUE(std::isfinite(m.summary.table_mean[t])) << m.name;
  }
  EvaluationRunInfo info;
  info.protocol = "p2";
  info.options = options;
  const nlohmann::json j = nlohmann::json::parse(P2ResultToJson(r, info));
  // metrics.json and the report hold what was computed: each method's curve at the report
  // frames, and per action its window count and curve (two decimals in the report).
  const std::string md = P2ResultToMarkdown(r, info);
  auto row = [](const std::string& name, const Eigen::VectorXd& v) {
    std::string out = "| " + name + " |";
    char cell[32];
    for (int i = 0; i < v.size(); ++i) {
      std::snprintf(cell, sizeof cell, " %.2f |", v[i]);
      out += cell;
    }
    return out + "\n";
  };
  for (const auto& m : r.methods) {
    SCOPED_TRACE(m.name);
    const Eigen::VectorXd at = MeanAngleErrorSummary::AtReportFrames(m.summary.table_mean);
    ASSERT_EQ(at.size(), 8);
    const nlohmann::json& json_at = j["methods"][m.name]["overall"]["at_report_frames"];
    ExpectFiniteCurve(json_at, 8, m.name + " p2 table");
    for (int i = 0; i < 8; ++i) EXPECT_NEAR(json_at[i].get<double>(), at[i], 1e-12) << i;
    EXPECT_NE(md.find("\n" + row(m.name, at)), std::string::npos) << row(m.name, at) << md;
    for (std::size_t a = 0; a < m.summary.actions.size(); ++a) {
      EXPECT_EQ(m.summary.num_windows[a], 2);
      const std::string action_row =
          row(m.summary.actions[a] + " | 2",
              MeanAngleErrorSummary::AtReportFrames(m.summary.action_mean[a]));
      EXPECT_NE(md.find(action_row), std::string::npos) << action_row;
    }
  }
  const WindowRef& ref = selection.windows[0];
  const EfficiencyNumbers e = MeasureEfficiency(
      *predictor, s5.motions[ref.sequence].values.middleCols(ref.start, 50), 5, 2);
  EXPECT_EQ(e.num_parameters, predictor->model().params.data().size());
  EXPECT_GT(e.forecast_latency_ms, 0.0);
}

}  // namespace
}  // namespace foresight
