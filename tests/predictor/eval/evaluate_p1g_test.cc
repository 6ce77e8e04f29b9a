// Tests predictor/src/eval/evaluate_p1g.cc (and p1g's part of report.cc): the frame L of a window
// against a closed-form root path with a known heading, zero velocity and constant velocity
// against calculations that do not go through frame L, the metrics' definitions (coverage of a
// method whose truth is its mean, the Gaussian CRPS against the ensemble estimator), and a small
// slice of the P1 windows (methods, determinism, metrics.json).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "common/random_model.h"
#include "common/test_util.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/evaluation.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/metrics.h"
#include "foresight/predictor/root_forecast.h"
#include "foresight/predictor/root_motion.h"
#include "foresight/predictor/root_trajectory.h"
#include "foresight/predictor/rotation.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {
namespace {

using Eigen::Vector3d;

constexpr double kTolerance = 1e-9;  // m (and rad): sums of a few hundred millimetre steps
constexpr int kH = 12, kF = 50;

const MotionSet& S9At50Hz() {
  static const MotionSet set = LoadMotions(testing::DataRoot(), std::vector<std::string>{"S9"},
                                           LoadOptions{.downsample_to_25hz = false});
  return set;
}

// A 50 Hz recording whose root turns at omega rad per frame about +y and moves d mm per frame
// along its own +z, with a fixed body pose (the joint exp-maps of a real frame). The exp-map
// increment is (0, -omega, 0): the archive's matrix is the transposed Rodrigues (evaluation.md
// 2), so it is R_y(omega), and the heading of 50 Hz frame f is omega f. (The archive's Rodrigues
// divides by |r| + float32 eps, so the turn per frame is TurnPerFrame(omega), 1e-5 less.)
Motion MakeTurningMotion(int num_frames, double omega, double d_mm) {
  Motion m;
  m.id = SequenceId{"S9", "walking", 1};
  m.fps = kArchiveFps;
  m.values.resize(kArchiveValuesPerFrame, num_frames);
  const Eigen::VectorXd body = S9At50Hz().motions.at(0).values.col(400);
  for (int f = 0; f < num_frames; ++f) {
    m.values.col(f) = body;
    m.values.col(f).head<6>() << 0.0, 0.0, d_mm, 0.0, -omega, 0.0;
  }
  return m;
}

double TurnPerFrame(double omega) {
  const Eigen::Matrix3d R = ExpmapToRotation(Vector3d(0.0, -omega, 0.0));
  return std::atan2(R(0, 2), R(2, 2));
}

// The closed form of MakeTurningMotion's root in the heading frame of 50 Hz frame f0: the step
// into frame i is R_y(omega (i - 1 - f0)) (0, 0, d), so p(f) sums those steps from f0 to f.
Vector3d TurningRootInFrameOf(int f0, int f, double omega, double d) {
  Vector3d p = Vector3d::Zero();
  auto step = [&](int i) {
    const double a = TurnPerFrame(omega) * (i - 1 - f0);
    return Vector3d(d * std::sin(a), 0.0, d * std::cos(a));
  };
  for (int i = f0 + 1; i <= f; ++i) p += step(i);
  for (int i = f + 1; i <= f0; ++i) p -= step(i);
  return p;
}

Eigen::Matrix3d RotY(double a) {
  return Eigen::AngleAxisd(a, Vector3d::UnitY()).toRotationMatrix();
}

TEST(EvaluateP1gTest, GlobalWindowMatchesTheClosedFormOfATurningWalk) {
  const double omega = 0.01, d = 0.012;  // rad and m per 50 Hz frame
  const double turn = TurnPerFrame(omega);
  const Motion motion = MakeTurningMotion(400, omega, 1000.0 * d);
  const RootTrajectory root = IntegrateRootTrajectory(motion.values, 0, motion.num_frames() - 1);
  const int start = 60;                 // 25 Hz; the last observed 50 Hz frame is 142,
  const int f0 = 2 * (start + kH - 1);  // where the heading is 1.42 rad: the rotation into
  const GlobalWindow w = MakeGlobalWindow(motion, root, start, kH, kF);  // L is far from I
  ASSERT_EQ(w.past_values.cols(), kH);
  ASSERT_EQ(static_cast<int>(w.past_X_LH.size()), kH);
  ASSERT_EQ(static_cast<int>(w.true_p_LJ.size()), kF);
  EXPECT_TRUE(w.past_values.col(kH - 1).isApprox(motion.values.col(f0)));
  EXPECT_TRUE(w.past_X_LH.back().matrix().isIdentity(0.0));
  const Eigen::Matrix3Xd p_HJ =
      CalcJointPositionsFromArchiveFrame(H36mSkeleton(), motion.values.col(0));
  for (int i = 0; i < kH; ++i) {
    const int f = 2 * (start + i);
    EXPECT_TRUE(testing::CompareMatrices(w.past_X_LH[i].translation(),
                                         TurningRootInFrameOf(f0, f, omega, d), kTolerance));
    EXPECT_TRUE(testing::CompareMatrices(w.past_X_LH[i].linear(), RotY(turn * (f - f0)), 1e-12));
  }
  for (int k = 1; k <= kF; ++k) {
    const int f = f0 + 2 * k;
    const Vector3d p_L = TurningRootInFrameOf(f0, f, omega, d);
    // The truth: the body pose turned by the heading change and carried to the root.
    const Eigen::Matrix3Xd expected = (RotY(turn * (f - f0)) * p_HJ).colwise() + p_L;
    EXPECT_TRUE(testing::CompareMatrices(w.true_p_LJ[k - 1], expected, kTolerance)) << "k " << k;
    EXPECT_NEAR(w.true_root_path(0, k - 1), p_L.z(), kTolerance);  // forward = +z of L
    EXPECT_NEAR(w.true_root_path(1, k - 1), p_L.x(), kTolerance);  // lateral = +x of L
    EXPECT_NEAR(w.true_root_path(2, k - 1), turn * (f - f0), 1e-12);
  }
  // A window that does not fit is named.
  EXPECT_THROW(MakeGlobalWindow(motion, root, 200, kH, kF), std::invalid_argument);
}

TEST(EvaluateP1gTest, BaselinesOnTheTurningWalk) {
  const double omega = 0.01, d = 0.012;
  const double turn = TurnPerFrame(omega);
  const Motion motion = MakeTurningMotion(400, omega, 1000.0 * d);
  const RootTrajectory root = IntegrateRootTrajectory(motion.values, 0, motion.num_frames() - 1);
  const int start = 60, f0 = 2 * (start + kH - 1);
  const GlobalWindow w = MakeGlobalWindow(motion, root, start, kH, kF);
  const GlobalMethodList methods = MakeP1gMethods(testing::MakeRandomModel(kH, kF), nullptr);
  ASSERT_EQ(methods.size(), 2u);  // no root forecaster in the random model
  const Eigen::Matrix3Xd p_HJ =
      CalcJointPositionsFromArchiveFrame(H36mSkeleton(), motion.values.col(0));

  // Zero velocity: the root FDE is the true displacement, the MPJPE the kept joints' motion.
  const Occupancy zero = CalcGlobalOccupancy(methods[0], Occupancy{}, w);
  const GlobalWindowMetrics zm = CalcGlobalWindowMetrics(zero, w.true_p_LJ);
  for (int k = 1; k <= kF; ++k) {
    const int f = f0 + 2 * k;
    const Vector3d p_L = TurningRootInFrameOf(f0, f, omega, d);
    EXPECT_NEAR(zm.root_error[k - 1], p_L.norm(), kTolerance);
    double mpjpe = 0.0;
    for (const int j : KeptJoints()) {
      mpjpe += (RotY(turn * (f - f0)) * p_HJ.col(j) + p_L - p_HJ.col(j)).norm() / 16.0;
    }
    EXPECT_NEAR(zm.mpjpe[k - 1], mpjpe, kTolerance);
    EXPECT_EQ(zm.radius[k - 1], 0.0);
    EXPECT_EQ(zm.coverage[k - 1], 0.0);
  }
  // Zero velocity's CRPS is its mean absolute error per coordinate.
  double mae = 0.0;
  for (const int j : KeptJoints()) {
    mae += (w.true_p_LJ[kF - 1].col(j) - zero.mean_p_HJ[kF].col(j)).cwiseAbs().sum() / 48.0;
  }
  EXPECT_NEAR(zm.crps[kF - 1], mae, 1e-12);

  // Constant velocity with a still body (covariance 0): the root moves along the chord velocity
  // of the last 5 intervals of 25 Hz poses, turning at their mean yaw rate, from the closed form.
  const Occupancy still_H = MakeStillOccupancy(motion.values.col(f0), kF);
  const Occupancy cv = CalcGlobalOccupancy(methods[1], still_H, w);
  const Vector3d v = (Vector3d::Zero() - TurningRootInFrameOf(f0, f0 - 10, omega, d)) / 0.2;
  const double yaw_rate = 10.0 * turn / 0.2;
  for (int k = 1; k <= kF; ++k) {
    const double tau = 0.04 * k;
    const Eigen::Matrix3Xd expected = (RotY(yaw_rate * tau) * p_HJ).colwise() + v * tau;
    EXPECT_TRUE(testing::CompareMatrices(cv.mean_p_HJ[k], expected, kTolerance)) << "k " << k;
    // The root's spread: the horizontal acceleration term only, 2.80 (0.5 m/s² tau² / 2).
    EXPECT_NEAR(cv.CalcRadius95(k, 0), 2.80 * 0.25 * tau * tau, 1e-12);
  }
}

TEST(EvaluateP1gTest, MetricsOfAForecastWhoseTruthIsItsMean) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.01, 0.2);
  const int F = 4;
  Occupancy occ;
  occ.mean_p_HJ.assign(F + 1, Eigen::Matrix3Xd::Random(3, kNumJoints));
  occ.sigma_p_HJ.resize(F + 1);
  occ.cov_p_HJ.resize(F + 1);
  for (int k = 0; k <= F; ++k) {
    occ.sigma_p_HJ[k] = Eigen::Matrix3Xd::NullaryExpr(3, kNumJoints, [&] { return u(rng); });
    for (int j = 0; j < kNumJoints; ++j) {
      occ.cov_p_HJ[k].push_back(occ.sigma_p_HJ[k].col(j).array().square().matrix().asDiagonal());
    }
  }
  std::vector<Eigen::Matrix3Xd> truth(occ.mean_p_HJ.begin() + 1, occ.mean_p_HJ.end());
  const GlobalWindowMetrics m = CalcGlobalWindowMetrics(occ, truth);
  // CRPS of N(mu, s²) at mu: s (2 phi(0) - 1/sqrt(pi)) = s (sqrt(2/pi) - 1/sqrt(pi)).
  const double c0 = std::sqrt(2.0 / std::numbers::pi) - 1.0 / std::sqrt(std::numbers::pi);
  for (int k = 1; k <= F; ++k) {
    EXPECT_EQ(m.coverage[k - 1], 1.0);
    EXPECT_EQ(m.coverage_axis[k - 1], 1.0);
    EXPECT_EQ(m.root_covered[k - 1], 1.0);
    EXPECT_EQ(m.mpjpe[k - 1], 0.0);
    EXPECT_EQ(m.root_error[k - 1], 0.0);
    double crps = 0.0, radius = 0.0;
    for (const int j : KeptJoints()) {
      crps += c0 * occ.sigma_p_HJ[k].col(j).sum() / 48.0;
      radius += 2.80 * occ.sigma_p_HJ[k].col(j).maxCoeff() / 16.0;
    }
    EXPECT_NEAR(m.crps[k - 1], crps, 1e-15);
    EXPECT_NEAR(m.radius[k - 1], radius, 1e-15);
    EXPECT_NEAR(m.root_radius[k - 1], 2.80 * occ.sigma_p_HJ[k].col(0).maxCoeff(), 1e-15);
  }
  // Moved just outside every sphere (along the axis of the largest sigma): coverage 0.
  for (int k = 1; k <= F; ++k) {
    for (int j = 0; j < kNumJoints; ++j) {
      Eigen::Index a;
      const double s = occ.sigma_p_HJ[k].col(j).maxCoeff(&a);
      truth[k - 1](a, j) += 2.80 * s * (1.0 + 1e-9);
    }
  }
  const GlobalWindowMetrics out = CalcGlobalWindowMetrics(occ, truth);
  for (int k = 1; k <= F; ++k) {
    EXPECT_EQ(out.coverage[k - 1], 0.0);
    EXPECT_EQ(out.root_covered[k - 1], 0.0);
  }
}

TEST(EvaluateP1gTest, GaussianCrpsMatchesTheEnsembleEstimator) {
  const double mu = 0.3, sigma = 0.07;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(mu, sigma);
  std::vector<double> x(200000);
  for (double& v : x) v = normal(rng);
  for (const double y : {0.3, 0.25, 0.45, 0.9}) {
    Occupancy occ = MakeStillOccupancy(S9At50Hz().motions.at(0).values.col(0), 1);
    occ.mean_p_HJ[1].setConstant(mu);
    occ.sigma_p_HJ[1].setConstant(sigma);
    std::vector<Eigen::Matrix3Xd> truth = {Eigen::Matrix3Xd::Constant(3, kNumJoints, y)};
    const double gaussian = CalcGlobalWindowMetrics(occ, truth).crps[0];
    EXPECT_NEAR(gaussian, CalcCrpsEnsemble(x, y), 2e-3 * sigma) << "y " << y;
  }
}

// A root model of the right shapes with random GP parameters (as tests/common/random_model.cc
// does for the body): the plumbing of the learned method, not its quality.
RootModel MakeRandomRootModel(std::uint64_t seed) {
  RootModel r;
  GpConfig config;
  config.input_size = 3 * (kH - 1);
  config.output_size = kF;
  config.num_inducing = 8;
  r.params = GpParameters(config, kNumRootComponents);
  testing::RandomizeGpParameters(seed, &r.params);
  r.num_past_poses = kH;
  r.input_scale = Vector3d(0.3, 0.05, 0.2);
  r.output_scale = Vector3d(1.0, 0.3, 0.5);
  return r;
}

class P1gSliceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new PredictorModel(testing::MakeRandomModel(kH, kF));
    model_->root = MakeRandomRootModel(5);
    selection_ = new TestWindowSelection(SelectP1TestWindows(DownsampleMotionSet(S9At50Hz())));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete selection_;
  }
  static P1gResult Run(const PredictorModel& model, int threads, int max_windows,
                       std::vector<std::string>* notes = nullptr) {
    EvaluationOptions options;
    options.num_samples = 40;
    options.num_stochastic_samples = 40;
    options.num_threads = threads;
    options.max_windows = max_windows;
    return EvaluateP1g(MakeP1gMethods(model, notes), std::make_shared<const MotionPredictor>(model),
                       S9At50Hz(), *selection_, options);
  }
  static PredictorModel* model_;
  static TestWindowSelection* selection_;
};
PredictorModel* P1gSliceTest::model_ = nullptr;
TestWindowSelection* P1gSliceTest::selection_ = nullptr;

TEST_F(P1gSliceTest, ZeroVelocityRootFdeIsTheTrueDisplacement) {
  const int W = 5;
  const P1gResult r = Run(*model_, 2, W);
  ASSERT_EQ(r.selection.num_windows, W);
  ASSERT_EQ(r.methods.size(), 3u);
  EXPECT_EQ(r.methods[0].name, "zero_velocity");
  EXPECT_EQ(r.methods[1].name, "constant_velocity");
  EXPECT_EQ(r.methods[2].name, "learned_root");
  // The displacement of the integrated root in the archive frame, not through frame L.
  Eigen::VectorXd expected = Eigen::VectorXd::Zero(kF);
  for (int w = 0; w < W; ++w) {
    const WindowRef& ref = selection_->windows[w];
    const Motion& m = S9At50Hz().motions[ref.sequence];
    const RootTrajectory root = IntegrateRootTrajectory(m.values, 0, m.num_frames() - 1);
    const int f0 = 2 * (ref.start + kH - 1);
    for (int k = 1; k <= kF; ++k) {
      expected[k - 1] += (root.position[f0 + 2 * k] - root.position[f0]).norm() / W;
    }
  }
  const GlobalMetricCurves& zero = r.methods[0].summary.all;
  EXPECT_TRUE(testing::CompareMatrices(zero.mean.root_error, expected, 1e-12));
  EXPECT_NEAR(zero.root_ade[kF - 1], expected.mean(), 1e-12);
  EXPECT_EQ(zero.mean.root_radius.maxCoeff(), 0.0);
  EXPECT_TRUE(r.methods[0].deterministic);
  EXPECT_EQ(r.methods[1].num_samples, 40);
  // Per action: the first windows are all S9 directions.
  ASSERT_EQ(r.methods[0].summary.group.count("directions"), 1u);
  EXPECT_EQ(r.methods[0].summary.group.at("directions").num_windows, W);
  for (const auto& m : r.methods) {
    EXPECT_TRUE(m.summary.all.mean.crps.allFinite()) << m.name;
    EXPECT_TRUE(m.summary.all.mean.radius.allFinite()) << m.name;
  }
}

TEST_F(P1gSliceTest, DeterministicOverThreadsAndTheJsonHasTheReportSteps) {
  const P1gResult a = Run(*model_, 1, 4), b = Run(*model_, 2, 4);
  ASSERT_EQ(a.methods.size(), b.methods.size());
  for (std::size_t m = 0; m < a.methods.size(); ++m) {
    const GlobalWindowMetrics &x = a.methods[m].summary.all.mean,
                              &y = b.methods[m].summary.all.mean;
    EXPECT_EQ(x.crps, y.crps);
    EXPECT_EQ(x.coverage, y.coverage);
    EXPECT_EQ(x.root_error, y.root_error);
  }
  EvaluationRunInfo info;
  info.protocol = "p1g";
  const nlohmann::json j = nlohmann::json::parse(P1gResultToJson(a, info, {"a note"}));
  EXPECT_EQ(j["configuration"]["protocol"], "p1g");
  EXPECT_EQ(j["notes"][0], "a note");
  EXPECT_EQ(j["method_order"].size(), 3u);
  const nlohmann::json& at2 = j["methods"]["learned_root"]["overall"]["at"]["2.00s"];
  EXPECT_EQ(at2["step"], 50);
  EXPECT_DOUBLE_EQ(at2["root_fde"].get<double>(), a.methods[2].summary.all.mean.root_error[49]);
  EXPECT_DOUBLE_EQ(at2["coverage95"].get<double>(), a.methods[2].summary.all.mean.coverage[49]);
  EXPECT_EQ(j["methods"]["zero_velocity"]["per_action"]["directions"]["num_windows"], 4);
  EXPECT_EQ(j["methods"]["constant_velocity"]["overall"]["curves"]["radius"].size(), 50u);
  const std::string md = P1gResultToMarkdown(a, info, {"a note"});
  EXPECT_NE(md.find("## overall (4 windows)"), std::string::npos);
  EXPECT_NE(md.find("- Note: a note"), std::string::npos);
}

TEST_F(P1gSliceTest, MethodsFollowTheModel) {
  // Without a root forecaster the learned method is left out, with a note.
  PredictorModel no_root = *model_;
  no_root.root.reset();
  std::vector<std::string> notes;
  const GlobalMethodList plain = MakeP1gMethods(no_root, &notes);
  ASSERT_EQ(plain.size(), 2u);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("learned_root left out"), std::string::npos);
  // Position calibration adds the default method again with its sigmas scaled.
  PredictorModel calibrated = *model_;
  calibrated.calibration.position_scale.assign(kF, 2.0);
  calibrated.calibration.activity_edges.clear();
  calibrated.calibration.activity_position_scale.clear();
  notes.clear();
  const P1gResult r = Run(calibrated, 2, 3, &notes);
  ASSERT_EQ(r.methods.size(), 4u);
  EXPECT_EQ(r.methods[3].name, "learned_root_calibrated");
  const GlobalMetricCurves &raw = r.methods[2].summary.all, &scaled = r.methods[3].summary.all;
  EXPECT_TRUE(testing::CompareMatrices(scaled.mean.radius, 2.0 * raw.mean.radius, 1e-12));
  EXPECT_TRUE(testing::CompareMatrices(scaled.mean.mpjpe, raw.mean.mpjpe, 0.0));
  EXPECT_TRUE((scaled.mean.coverage.array() >= raw.mean.coverage.array()).all());
}

}  // namespace
}  // namespace foresight
