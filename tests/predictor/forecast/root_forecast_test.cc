// Tests the learned root forecast (root_trajectory.h, root_forecast.h), model files of version 2
// (root and calibration) and the per-step calibration (calibration.h): integration against a
// closed-form turning walk, frames against known rotations, the root's occupancy against its
// definition, the variance model against synthetic data with a known variance, training on a
// real slice against constant velocity, version 1 files, and calibrated coverage.
#include "foresight/predictor/root_forecast.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include "common/random_model.h"
#include "common/test_util.h"
#include "foresight/predictor/calibration.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/root_trajectory.h"
#include "foresight/predictor/rotation.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {
namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;
constexpr double kPi = std::numbers::pi;

// a aᵀ entry by entry (Eigen's vectorised 3 x 1 outer product trips GCC 12's -Warray-bounds).
Matrix3d Outer(const Vector3d& a) {
  Matrix3d m;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m(i, j) = a(i) * a(j);
  }
  return m;
}

Matrix3d RotY(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitY()).toRotationMatrix(); }

// One subject's sequences at 50 Hz (the root increments are per 50 Hz frame), those `keep`
// accepts.
MotionSet Load50Hz(const std::string& subject, const std::function<bool(const SequenceId&)>& keep) {
  LoadOptions load;
  load.downsample_to_25hz = false;
  MotionSet set = LoadMotions(testing::DataRoot(), std::vector<std::string>{subject}, load);
  std::erase_if(set.motions, [&](const Motion& m) { return !keep(m.id); });
  return set;
}

auto ActionIs(std::string action) {
  return [action = std::move(action)](const SequenceId& id) { return id.action == action; };
}

// A walk that turns at a constant rate: per 50 Hz frame, the root turns by w about +y and moves
// v mm along its own +z.
Eigen::MatrixXd TurningWalk(int frames, double w, double v_mm) {
  Eigen::MatrixXd values = Eigen::MatrixXd::Zero(99, frames);
  for (int f = 1; f < frames; ++f) {
    values(2, f) = v_mm;
    values(4, f) = w;
  }
  return values;
}

TEST(RootTrajectoryTest, IntegratesATurningWalkInClosedForm) {
  const double w = 0.05, v = 20.0;  // 2.5 rad/s, 1 m/s at 50 Hz
  const RootTrajectory root = IntegrateRootTrajectory(TurningWalk(200, w, v), 0, 199);
  ASSERT_EQ(root.size(), 200);
  // The archive's exp-map of (0, w, 0) is a turn about +y by phi = -w (its Rodrigues convention,
  // rotation.h); frame f's increment is taken in the frame before it:
  // heading_n = n phi, T_n = sum_{i<n} R1^i (0, 0, v).
  const Matrix3d R1 = ExpmapToRotation(Vector3d(0, w, 0));
  const double phi = std::atan2(R1(0, 2), R1(2, 2));
  EXPECT_NEAR(std::abs(phi), w, 1e-6);
  Vector3d T = Vector3d::Zero();
  Matrix3d G = Matrix3d::Identity();
  for (int n = 0; n < 200; ++n) {
    if (n == 1 || n == 7 || n == 100 || n == 199) {
      EXPECT_NEAR(root.heading[n], n * phi, 1e-9) << n;  // unwrapped past pi (|n phi| up to 9.95)
      EXPECT_NEAR(root.position[n].x(), T.x(), 1e-12) << n;
      EXPECT_NEAR(root.position[n].y(), T.z(), 1e-12) << n;
    }
    T += G * Vector3d(0, 0, v / 1000.0);
    G = G * R1;
  }
  EXPECT_EQ(root.heading[0], 0.0);
  const Isometry3d X = root.Pose(100);
  EXPECT_TRUE(X.linear().isApprox(RotY(root.heading[100]), 1e-12));
  EXPECT_EQ(X.translation().y(), 0.0);
  EXPECT_THROW(IntegrateRootTrajectory(TurningWalk(10, w, v), 5, 10), std::invalid_argument);
}

TEST(RootTrajectoryTest, RelativePathInAZUpWorldWithKnownRotations) {
  // The simulation's convention: X_WH = R_WA RotY(heading), archive z -> world x, y -> z.
  Matrix3d R_WA0;
  R_WA0 << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  const double yaw0 = 0.7;
  const Matrix3d R_WA = Eigen::AngleAxisd(yaw0, Vector3d::UnitZ()).toRotationMatrix() * R_WA0;
  std::vector<Isometry3d> poses;
  for (int i = 0; i < 4; ++i) {
    Isometry3d X = Isometry3d::Identity();
    X.linear() = R_WA * RotY(0.3 * i);
    X.translation() = Vector3d(1.0 + 0.5 * i, -2.0, 0.9);  // moving along world +x
    poses.push_back(X);
  }
  const Eigen::Matrix3Xd path = CalcRelativeRootPath(poses, 3, Vector3d::UnitZ());
  // Pose 3 faces world yaw0 + 0.9; pose 0 is 1.5 m behind along world -x.
  const double heading3 = yaw0 + 0.9;
  const Vector3d d(-1.5, 0.0, 0.0);
  const Vector3d forward(std::cos(heading3), std::sin(heading3), 0.0);
  const Vector3d lateral = Vector3d::UnitZ().cross(forward);
  EXPECT_NEAR(path(0, 0), forward.dot(d), 1e-12);
  EXPECT_NEAR(path(1, 0), lateral.dot(d), 1e-12);
  EXPECT_NEAR(path(2, 0), -0.9, 1e-12);
  EXPECT_NEAR(path(2, 2), -0.3, 1e-12);
  EXPECT_EQ(path.col(3), Vector3d::Zero());
  // Turns beyond pi accumulate one interval at a time.
  std::vector<Isometry3d> spin(10, Isometry3d::Identity());
  for (int i = 0; i < 10; ++i) spin[i].linear() = RotY(0.5 * i);
  EXPECT_NEAR(CalcRelativeRootPath(spin, 0, Vector3d::UnitY())(2, 9), 4.5, 1e-12);
}

// A root model whose GP forecasts 0 with no latent spread: W = 0 (MakeRootModel's defaults).
RootModel ZeroRootModel(int H, int F) {
  RootModel m;
  GpConfig config;
  config.input_size = 3 * (H - 1);
  config.output_size = F;
  config.num_inducing = 4;
  m.params = GpParameters(config, kNumRootComponents);
  m.num_past_poses = H;
  return m;
}

TEST(RootForecastTest, OccupancyFollowsTheRootForecastAndItsLinearisedYaw) {
  const int F = 3;
  Occupancy occ_H;
  occ_H.mean_p_HJ.assign(F + 1, Eigen::Matrix3Xd(3, 2));
  occ_H.sigma_p_HJ.assign(F + 1, Eigen::Matrix3Xd::Zero(3, 2));
  occ_H.cov_p_HJ.assign(F + 1, std::vector<Matrix3d>(2, Matrix3d::Zero()));
  for (int k = 0; k <= F; ++k) {
    occ_H.mean_p_HJ[k].col(0).setZero();         // joint 0 at the root
    occ_H.mean_p_HJ[k].col(1) << 0.5, 1.0, 0.0;  // joint 1 above and beside it
    occ_H.cov_p_HJ[k][1] = 0.01 * Matrix3d::Identity();
  }
  Forecast root;
  root.num_groups = 3;
  root.num_steps = F;
  root.num_factors = 1;
  root.mean = Eigen::MatrixXd::Zero(F, 3);
  root.psi = Eigen::MatrixXd::Zero(F, 3);
  root.noise_var = Eigen::MatrixXd::Zero(F, 3);
  root.mean.row(2) << 1.0, 0.2, kPi / 2;  // step 3: 1 m ahead, 0.2 m left, a quarter turn
  root.noise_var.row(2) << 0.04, 0.01, 0.09;
  const Isometry3d X_AH = Isometry3d(Eigen::Translation3d(2.0, 0.0, 3.0)) * Isometry3d(RotY(0.4));
  const Occupancy occ = ApplyRootForecast(occ_H, root, X_AH, Vector3d::UnitY());
  // Step 0: only the frame changes.
  EXPECT_TRUE(occ.mean_p_HJ[0].col(1).isApprox(X_AH * Vector3d(0.5, 1.0, 0), 1e-12));
  // Step 3: forward is H's +z, lateral H's +x (up x forward), then the body turned by pi/2.
  const Vector3d forward = RotY(0.4) * Vector3d::UnitZ(), lateral = RotY(0.4) * Vector3d::UnitX();
  const Vector3d p3 = X_AH.translation() + 1.0 * forward + 0.2 * lateral;
  const Matrix3d R3 = RotY(kPi / 2) * RotY(0.4);
  EXPECT_TRUE(occ.mean_p_HJ[3].col(0).isApprox(p3, 1e-12));
  const Vector3d r = R3 * Vector3d(0.5, 1.0, 0);
  EXPECT_TRUE(occ.mean_p_HJ[3].col(1).isApprox(p3 + r, 1e-12));
  const Vector3d t = Vector3d::UnitY().cross(r);
  const Matrix3d expected =
      0.01 * Matrix3d::Identity() + 0.04 * Outer(forward) + 0.01 * Outer(lateral) + 0.09 * Outer(t);
  EXPECT_TRUE(testing::CompareMatrices(occ.cov_p_HJ[3][1], expected, 1e-14));
  EXPECT_NEAR(occ.sigma_p_HJ[3](0, 1), std::sqrt(expected(0, 0)), 1e-14);
  // The yaw's variance does not move a joint on the vertical axis through the root.
  EXPECT_TRUE(testing::CompareMatrices(occ.cov_p_HJ[3][0],
                                       0.04 * Outer(forward) + 0.01 * Outer(lateral), 1e-14));
  root.num_steps = 2;
  EXPECT_THROW(ApplyRootForecast(occ_H, root, X_AH, Vector3d::UnitY()), std::invalid_argument);
}

TEST(RootForecastTest, VarianceModelRecoversAKnownSpeedDependence) {
  // Windows whose past moves at speed s and whose future deviates with variance a + b s^2
  // (forward), d w^2 (yaw) and a constant (lateral); the zero model's mean is 0.
  const int H = 6, F = 4;
  const RootForecaster zero(ZeroRootModel(H, F));
  RootWindowSet windows;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.0, 1.5);
  const double a = 0.01, b = 0.2, d = 0.05;
  for (int n = 0; n < 20000; ++n) {
    const double s = uniform(rng), w = uniform(rng);
    Eigen::Matrix3Xd path = Eigen::Matrix3Xd::Zero(3, H + F);
    for (int i = 0; i < H; ++i) {
      path(0, i) = -s * (H - 1 - i) * 0.04;
      path(2, i) = -w * (H - 1 - i) * 0.04;
    }
    for (int k = 0; k < F; ++k) {
      path(0, H + k) = std::sqrt(a + b * s * s) * normal(rng);
      path(1, H + k) = 0.1 * normal(rng);
      path(2, H + k) = std::sqrt(d * w * w) * normal(rng);
    }
    windows.paths.push_back(path);
  }
  const RootModel fitted = FitRootNoiseModel(zero, windows);
  for (int k = 0; k < F; ++k) {
    EXPECT_NEAR(fitted.noise_a(k, 0), a, 0.1 * a) << k;
    EXPECT_NEAR(fitted.noise_speed(k, 0), b, 0.1 * b) << k;
    EXPECT_NEAR(fitted.noise_a(k, 1), 0.01, 0.001) << k;
    EXPECT_LT(fitted.noise_speed(k, 1), 0.002) << k;
    EXPECT_NEAR(fitted.noise_yaw_rate(k, 2), d, 0.1 * d) << k;
    EXPECT_LT(fitted.noise_a(k, 2), 0.002) << k;
  }
  // The forecast uses it: a faster past, a wider forward spread.
  const RootForecaster model(fitted);
  const Forecast slow = model.CalcForecastFromPath(windows.paths[0].leftCols(H));
  const RootInput in = MakeRootInput(fitted, windows.paths[0]);
  EXPECT_NEAR(slow.noise_var(0, 0),
              fitted.noise_a(0, 0) + fitted.noise_speed(0, 0) * in.speed * in.speed +
                  fitted.noise_yaw_rate(0, 0) * in.yaw_rate * in.yaw_rate,
              1e-12);
}

TEST(RootForecastTest, SpeedBinsRecoverANonMonotoneSpeedDependence) {
  // A person starting or stopping (0.3-0.8 m/s here) is less predictable than one walking
  // steadily (above 0.8 m/s): forward variance 0.01 / 0.05 / 0.02 in the three bins, which no
  // a + b s^2 can fit. A fourth bin above 1.45 m/s holds too few windows and is merged.
  const int H = 6, F = 3;
  const RootForecaster zero(ZeroRootModel(H, F));
  RootWindowSet windows;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.0, 1.46);
  const std::array<double, 3> var = {0.01, 0.05, 0.02};
  for (int n = 0; n < 30000; ++n) {
    const double s = uniform(rng);
    const int bin = s < 0.3 ? 0 : s < 0.8 ? 1 : 2;
    Eigen::Matrix3Xd path = Eigen::Matrix3Xd::Zero(3, H + F);
    for (int i = 0; i < H; ++i) path(0, i) = -s * (H - 1 - i) * 0.04;
    for (int k = 0; k < F; ++k) {
      path(0, H + k) = std::sqrt(var[bin]) * normal(rng);
      path(1, H + k) = 0.1 * normal(rng);
    }
    windows.paths.push_back(path);
  }
  const std::array<double, 3> edges = {0.3, 0.8, 1.45};
  const RootModel fitted = FitRootNoiseModel(zero, windows, edges, 500);
  ASSERT_TRUE(fitted.IsValid(nullptr));
  EXPECT_EQ(fitted.noise_bin_edges, (std::vector<double>{0.3, 0.8}));
  ASSERT_EQ(fitted.noise_bin_a.size(), 2u);
  const RootForecaster model(fitted);
  for (int k = 0; k < F; ++k) {
    EXPECT_NEAR(fitted.noise_a(k, 0), var[0], 0.1 * var[0]) << k;
    EXPECT_NEAR(fitted.noise_a(k, 0) + fitted.noise_bin_a[0](k, 0), var[1], 0.1 * var[1]) << k;
    EXPECT_NEAR(fitted.noise_a(k, 0) + fitted.noise_bin_a[1](k, 0), var[2], 0.1 * var[2]) << k;
    EXPECT_LT(fitted.noise_speed(k, 0), 0.003) << k;
    // The lateral spread does not depend on the speed.
    EXPECT_NEAR(fitted.noise_a(k, 1), 0.01, 0.001) << k;
    EXPECT_LT(fitted.noise_bin_a[0](k, 1), 0.001) << k;
  }
  // An edge belongs to the bin above; the forecast takes the intercept of its window's bin.
  EXPECT_EQ(fitted.NoiseIntercept(0.8), fitted.noise_a + fitted.noise_bin_a[1]);
  EXPECT_EQ(fitted.NoiseIntercept(0.79), fitted.noise_a + fitted.noise_bin_a[0]);
  EXPECT_EQ(fitted.NoiseIntercept(0.0), fitted.noise_a);
  for (const double s : {0.1, 0.4, 0.6, 0.9, 1.2}) {
    Eigen::Matrix3Xd past = Eigen::Matrix3Xd::Zero(3, H);
    for (int i = 0; i < H; ++i) past(0, i) = -s * (H - 1 - i) * 0.04;
    const Forecast f = model.CalcForecastFromPath(past);
    const int bin = s < 0.3 ? 0 : s < 0.8 ? 1 : 2;
    const double intercept =
        fitted.noise_a(1, 0) + (bin > 0 ? fitted.noise_bin_a[bin - 1](1, 0) : 0.0);
    EXPECT_NEAR(f.noise_var(1, 0), intercept + fitted.noise_speed(1, 0) * s * s, 1e-9) << s;
  }
  // What IsValid names.
  RootModel bad = fitted;
  bad.noise_bin_edges = {0.8, 0.3};
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("speed bins"));
  bad = fitted;
  bad.noise_bin_a.pop_back();
  EXPECT_FALSE(bad.IsValid(&error));
  bad = fitted;
  bad.noise_bin_a[0](0, 0) = -1.0;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THROW(FitRootNoiseModel(zero, windows, std::array<double, 2>{0.8, 0.3}),
               std::invalid_argument);
}

// A turn is kept, a jump of the heading (or a NaN) is not, and what is kept stays in order with
// its sequence and start.
TEST(RootForecastTest, HeadingGlitchesAreLeftOutOfTheRootWindows) {
  RootWindowSet w;
  auto add = [&](double step, int at, double jump, int sequence) {
    Eigen::Matrix3Xd path = Eigen::Matrix3Xd::Zero(3, 8);
    for (int c = 1; c < 8; ++c) path(2, c) = path(2, c - 1) + (c == at ? jump : step);
    w.paths.push_back(path);
    w.sequence.push_back(sequence);
    w.start.push_back(10 * sequence);
  };
  add(0.25, 3, 0.25, 0);                                            // 6.25 rad/s: a fast turn
  add(0.01, 3, 1.2, 1);                                             // a jump
  add(-0.05, 7, -(kMaxRootYawStep + 1e-6), 2);                      // just over, at the end
  add(0.0, 2, std::numeric_limits<double>::quiet_NaN(), 3);         // no heading
  add(-(kMaxRootYawStep - 1e-9), 1, -(kMaxRootYawStep - 1e-9), 4);  // just under: kept
  EXPECT_EQ(DropHeadingGlitches(&w), 3u);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w.sequence, (std::vector<int>{0, 4}));
  EXPECT_EQ(w.start, (std::vector<int>{0, 40}));
  EXPECT_NEAR(w.paths[1](2, 7), -7 * kMaxRootYawStep, 1e-8);
  EXPECT_THROW(DropHeadingGlitches(&w, 0.0), std::invalid_argument);

  // In the archive: S5's second sittingdown has them (the root bends far from upright), its
  // walking none.
  const MotionSet set = Load50Hz("S5", [](const SequenceId& id) {
    return id.subaction == 2 && (id.action == "walking" || id.action == "sittingdown");
  });
  ASSERT_EQ(set.num_sequences(), 2);
  RootWindowSet windows = BuildRootWindows(set, 12, 50, 5, 0.0, 1.0);
  auto walking = [&](const RootWindowSet& w) {
    return std::count_if(w.sequence.begin(), w.sequence.end(),
                         [&](int s) { return set.motions[s].id.action == "walking"; });
  };
  const std::size_t before = windows.size();
  const auto walking_before = walking(windows);
  const std::size_t dropped = DropHeadingGlitches(&windows);
  EXPECT_GT(dropped, 10u);
  EXPECT_EQ(walking(windows), walking_before);
  EXPECT_EQ(windows.size() + dropped, before);
}

TEST(RootForecastTest, TrainedOnASliceBeatsConstantVelocityOnHeldOutWalking) {
  MotionSet set = Load50Hz("S1", ActionIs("walking"));
  ASSERT_EQ(set.num_sequences(), 2);
  const int H = 12, F = 50;
  const RootWindowSet train = BuildRootWindows(set, H, F, 1, 0.0, 0.8);
  const RootWindowSet val = BuildRootWindows(set, H, F, 3, 0.8, 1.0);
  ASSERT_GT(val.size(), 20u);
  for (std::size_t w = 0; w < val.size(); ++w) {
    const int T = (set.motions[val.sequence[w]].num_frames() + 1) / 2;
    ASSERT_GE(val.start[w], static_cast<int>(std::floor(0.8 * T)));
  }
  RootTrainOptions options;
  options.train.max_epochs = 20;
  options.train.minibatch_size = 256;
  const RootTrainResult result = TrainRootModel(options, train, val, H, F);
  ASSERT_NE(result.summary.status, TrainStatus::kFailed) << result.summary.message;
  ASSERT_EQ(result.model.noise_a.rows(), F);
  const RootForecaster forecaster(result.model);
  double learned = 0, cv = 0, z_in = 0;
  for (const auto& path : val.paths) {
    const Forecast f = forecaster.CalcForecastFromPath(path.leftCols(H));
    const Eigen::Vector2d v = -path.col(H - 1 - 5).head<2>() / 0.2;
    const Eigen::Vector2d truth = path.col(H - 1 + F).head<2>();
    learned += (truth - f.mean.row(F - 1).head<2>().transpose()).norm();
    cv += (truth - v * (F * 0.04)).norm();
    const double e = truth.x() - f.mean(F - 1, 0);
    z_in += std::abs(e) <= 1.96 * std::sqrt(f.CalcCovariance(0)(F - 1, F - 1)) ? 1.0 : 0.0;
  }
  EXPECT_LT(learned, 0.8 * cv) << "learned " << learned / val.size() << " m, constant velocity "
                               << cv / val.size() << " m";
  // The variance model was fitted on these windows: its 95 % interval covers about 95 %.
  EXPECT_NEAR(z_in / val.size(), 0.95, 0.06);
}

TEST(ModelFileVersion2Test, RootAndCalibrationRoundTripAndVersion1StillLoads) {
  PredictorModel model = testing::MakeRandomModel();
  RootModel root = ZeroRootModel(7, 50);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  for (Eigen::Index i = 0; i < root.params.data().size(); ++i) {
    root.params.data()(i) = 0.1 * normal(rng);
  }
  for (int g = 0; g < 3; ++g) {
    for (int l = 0; l < root.params.config().num_latents; ++l) {
      root.params.view(g).C(l) = Eigen::MatrixXd::Identity(4, 4);  // a valid Cholesky factor
    }
  }
  root.input_scale = Vector3d(0.1, 0.2, 0.3);
  root.noise_a = Eigen::MatrixXd::Constant(50, 3, 0.01);
  root.noise_speed = Eigen::MatrixXd::Constant(50, 3, 0.02);
  root.noise_yaw_rate = Eigen::MatrixXd::Constant(50, 3, 0.03);
  root.noise_bin_edges = {0.2, 0.5};
  root.noise_bin_a = {Eigen::MatrixXd::Constant(50, 3, 0.04),
                      Eigen::MatrixXd::Constant(50, 3, 0.005)};
  ASSERT_TRUE(root.IsValid(nullptr));
  model.root = root;
  model.calibration.feature_scale.assign(50, 0.5);
  model.calibration.position_scale.assign(50, 1.25);
  model.calibration.fitted_on = "a test";
  for (int k = 0; k < 50; ++k) {
    model.calibration.scale_mixture.weight.push_back(0.6 + 0.001 * k);
    model.calibration.scale_mixture.narrow.push_back(0.3 + 0.002 * k);
    model.calibration.scale_mixture.wide.push_back(1.2 + 0.01 * k);
  }
  const auto dir = testing::ScratchDir();
  SavePredictorModel(model, dir / "v2.fsgp");
  const PredictorModel back = LoadPredictorModel(dir / "v2.fsgp");
  EXPECT_EQ(back.calibration.scale_mixture.weight, model.calibration.scale_mixture.weight);
  EXPECT_EQ(back.calibration.scale_mixture.narrow, model.calibration.scale_mixture.narrow);
  EXPECT_EQ(back.calibration.scale_mixture.wide, model.calibration.scale_mixture.wide);
  ASSERT_TRUE(back.root.has_value());
  EXPECT_EQ(back.root->params.data(), root.params.data());
  EXPECT_EQ(back.root->num_past_poses, 7);
  EXPECT_EQ(back.root->input_scale, root.input_scale);
  EXPECT_EQ(back.root->noise_speed, root.noise_speed);
  EXPECT_EQ(back.root->noise_bin_edges, root.noise_bin_edges);
  ASSERT_EQ(back.root->noise_bin_a.size(), 2u);
  EXPECT_EQ(back.root->noise_bin_a[0], root.noise_bin_a[0]);
  EXPECT_EQ(back.root->noise_bin_a[1], root.noise_bin_a[1]);
  EXPECT_EQ(back.root->NoiseIntercept(0.3)(4, 1), 0.01 + 0.04);
  EXPECT_EQ(back.calibration.feature_scale, model.calibration.feature_scale);
  EXPECT_EQ(back.calibration.position_scale, model.calibration.position_scale);
  EXPECT_EQ(back.calibration.fitted_on, "a test");
  EXPECT_EQ(back.params.data(), model.params.data());

  // The calibration scales the forecast's standard deviation, not its mean.
  const Motion m =
      DownsampleTo25Hz(ReadMotion(testing::DataRoot(), SequenceId{"S9", "walking", 1}));
  PredictorModel plain = model;
  plain.calibration = {};
  const Forecast a = MotionPredictor(plain).CalcForecast(m.values.middleCols(100, 12));
  const Forecast b = MotionPredictor(back).CalcForecast(m.values.middleCols(100, 12));
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_TRUE(testing::CompareMatrices(b.CalcCovariance(3), 0.25 * a.CalcCovariance(3), 1e-15));

  // A version 1 file: the same bytes with version 1, no calibration and no root in the header.
  PredictorModel v1_model = testing::MakeRandomModel();
  SavePredictorModel(v1_model, dir / "v1.fsgp");
  std::string bytes = ReadFile(dir / "v1.fsgp");
  std::uint64_t n_json = 0;
  std::memcpy(&n_json, bytes.data() + 12, 8);
  auto header = nlohmann::json::parse(bytes.substr(20, n_json));
  header.erase("calibration");
  header["format_version"] = 1;
  const std::string text = header.dump(1);
  std::string v1 = bytes.substr(0, 8);
  const std::uint32_t version = 1;
  const std::uint64_t n_text = text.size();
  v1.append(reinterpret_cast<const char*>(&version), 4);
  v1.append(reinterpret_cast<const char*>(&n_text), 8);
  v1 += text;
  v1 += bytes.substr(20 + n_json, bytes.size() - 20 - n_json - 4);
  const auto crc = static_cast<std::uint32_t>(
      crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(v1.data()), v1.size()));
  v1.append(reinterpret_cast<const char*>(&crc), 4);
  WriteFileAtomically(dir / "v1_real.fsgp", v1);
  const PredictorModel old = LoadPredictorModel(dir / "v1_real.fsgp");
  EXPECT_FALSE(old.root.has_value());
  EXPECT_TRUE(old.calibration.empty());
  EXPECT_EQ(old.params.data(), v1_model.params.data());

  // A version 2 file must have its calibration.
  std::string v2_bad = v1;
  v2_bad[8] = 2;
  v2_bad.resize(v2_bad.size() - 4);
  const auto crc2 = static_cast<std::uint32_t>(
      crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(v2_bad.data()), v2_bad.size()));
  v2_bad.append(reinterpret_cast<const char*>(&crc2), 4);
  WriteFileAtomically(dir / "v2_bad.fsgp", v2_bad);
  EXPECT_THAT([&] { LoadPredictorModel(dir / "v2_bad.fsgp"); },
              ThrowsMessage<InputError>(HasSubstr("missing field 'calibration'")));
  // Activity bins: round trip, the bin of an activity, and what IsValid names.
  model.calibration.activity_edges = {0.1, 0.3};
  model.calibration.activity_position_scale = {
      std::vector<double>(50, 0.5), std::vector<double>(50, 0.75), std::vector<double>(50, 1.5)};
  SavePredictorModel(model, dir / "bins.fsgp");
  const PredictorModel binned = LoadPredictorModel(dir / "bins.fsgp");
  EXPECT_EQ(binned.calibration.activity_edges, model.calibration.activity_edges);
  EXPECT_EQ(binned.calibration.activity_position_scale, model.calibration.activity_position_scale);
  EXPECT_EQ(binned.calibration.ActivityBin(0.05), 0);
  EXPECT_EQ(binned.calibration.ActivityBin(0.1), 1);  // edges belong to the bin above
  EXPECT_EQ(binned.calibration.ActivityBin(0.29), 1);
  EXPECT_EQ(binned.calibration.ActivityBin(7.0), 2);
  EXPECT_EQ(binned.calibration.ActivityBin(std::nan("")), -1);
  EXPECT_EQ(binned.calibration.PositionScale(0.2)[7], 0.75);
  EXPECT_EQ(binned.calibration.PositionScale(std::nan(""))[7], 1.25);  // the pooled factors
  EXPECT_EQ(back.calibration.ActivityBin(0.2), -1);                    // no bins
  EXPECT_EQ(back.calibration.PositionScale(0.2)[7], 1.25);
  EXPECT_EQ(binned.calibration.PositionScale(0.2, true)[7], 0.75);  // no frozen factors: these
  // Frozen-root factors: round trip and which the frozen root gets.
  model.calibration.frozen_position_scale.assign(50, 0.9);
  model.calibration.frozen_activity_position_scale = {
      std::vector<double>(50, 0.4), std::vector<double>(50, 0.6), std::vector<double>(50, 1.1)};
  SavePredictorModel(model, dir / "frozen.fsgp");
  const PredictorModel frozen = LoadPredictorModel(dir / "frozen.fsgp");
  EXPECT_EQ(frozen.calibration.frozen_position_scale, model.calibration.frozen_position_scale);
  EXPECT_EQ(frozen.calibration.frozen_activity_position_scale,
            model.calibration.frozen_activity_position_scale);
  EXPECT_EQ(frozen.calibration.PositionScale(0.2, true)[7], 0.6);
  EXPECT_EQ(frozen.calibration.PositionScale(0.2, false)[7], 0.75);
  EXPECT_EQ(frozen.calibration.PositionScale(std::nan(""), true)[7], 0.9);  // the pooled ones
  PredictorModel bad = model;
  bad.calibration.activity_edges = {0.3, 0.1};
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("activity_edges must be finite and increasing"));
  bad.calibration.activity_edges = {0.1};
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("3 activity bins but 1 activity_edges"));
  bad = model;
  bad.calibration.frozen_activity_position_scale.pop_back();
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("2 frozen_activity_position_scale bins for 3 activity bins"));
  bad = model;
  bad.calibration.activity_position_scale[2].resize(49);
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("activity_position_scale[2] has 49 values"));
  // The scale mixture needs F values in each list and weights in [0, 1].
  bad = model;
  bad.calibration.scale_mixture = {std::vector<double>(50, 0.5), std::vector<double>(50, 0.4),
                                   std::vector<double>(50, 1.6)};
  EXPECT_TRUE(bad.IsValid(&error)) << error;
  bad.calibration.scale_mixture.weight[3] = 1.5;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("scale_mixture.weight[3] = 1.5"));
  bad.calibration.scale_mixture.weight[3] = 0.5;
  bad.calibration.scale_mixture.wide.resize(49);
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("scale_mixture.wide"));
  // Activity-binned feature factors and tails (version 5): round trip, which a window gets, and
  // what IsValid names.
  model.calibration.activity_feature_scale = {
      std::vector<double>(50, 0.3), std::vector<double>(50, 0.8), std::vector<double>(50, 1.4)};
  for (double narrow : {0.2, 0.4, 0.6}) {
    model.calibration.activity_scale_mixture.push_back({std::vector<double>(50, 0.6),
                                                        std::vector<double>(50, narrow),
                                                        std::vector<double>(50, 2.0 * narrow)});
  }
  SavePredictorModel(model, dir / "feature_bins.fsgp");
  const PredictorModel features = LoadPredictorModel(dir / "feature_bins.fsgp");
  EXPECT_EQ(features.calibration.activity_feature_scale, model.calibration.activity_feature_scale);
  ASSERT_EQ(features.calibration.activity_scale_mixture.size(), 3u);
  EXPECT_EQ(features.calibration.activity_scale_mixture[2].wide,
            model.calibration.activity_scale_mixture[2].wide);
  EXPECT_EQ(features.calibration.FeatureScale(0.2)[7], 0.8);
  EXPECT_EQ(features.calibration.FeatureScale(std::nan(""))[7], model.calibration.feature_scale[7]);
  EXPECT_EQ(features.calibration.Mixture(7.0).narrow[0], 0.6);
  EXPECT_EQ(features.calibration.Mixture(std::nan("")).narrow,
            model.calibration.scale_mixture.narrow);  // the pooled one
  EXPECT_EQ(back.calibration.FeatureScale(0.2)[7], back.calibration.feature_scale[7]);  // no bins
  bad = model;
  bad.calibration.activity_feature_scale.pop_back();
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("2 activity_feature_scale bins for 2 activity_edges"));
  bad = model;
  bad.calibration.activity_scale_mixture[1].weight[4] = -0.1;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("activity_scale_mixture[1].weight[4] = -0.1"));
  bad = model;
  bad.calibration.activity_position_scale.clear();
  bad.calibration.frozen_activity_position_scale.clear();
  EXPECT_TRUE(bad.IsValid(&error)) << error;  // feature bins alone have their edges
  // Bad factors are named.
  model.calibration.position_scale[3] = -1.0;
  EXPECT_FALSE(model.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("calibration.position_scale holds -1"));
}

// The q-quantile of v by sorting (an order statistic).
double SortedQuantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * (v.size() - 1))];
}

std::vector<double> DrawAbsMixture(double w, double a, double b, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform;
  std::vector<double> out(n);
  for (double& x : out) x = std::abs(normal(rng)) * (uniform(rng) < w ? a : b);
  return out;
}

// Ten joints of every part (hips, legs, spine, head, arms, hands) with `activity_bins` bins:
// the calibration options of these tests.
CalibrationOptions TenJointOptions(int activity_bins) {
  CalibrationOptions options;
  options.joints = {0, 1, 2, 3, 13, 15, 17, 19, 25, 27};
  options.activity_bins = activity_bins;
  return options;
}

// S1's walking and phoning tails: a still person and a moving one, for the activity bins.
CalibrationWindows WalkingAndPhoningWindows() {
  MotionSet set = Load50Hz(
      "S1", [](const SequenceId& id) { return id.action == "walking" || id.action == "phoning"; });
  return BuildCalibrationWindows(set, 12, 50, 0.8, 3);
}

PredictorModel UncalibratedPaperModel() {
  PredictorModel model = LoadPredictorModel(testing::TestDataDir().parent_path().parent_path() /
                                            "models" / "p1_6d_paper.fsgp");
  model.calibration = {};
  return model;
}

TEST(CalibrationTest, CalibratedModelCoversItsShareOfTheFittingWindows) {
  MotionSet set = Load50Hz("S1", ActionIs("walking"));
  const CalibrationWindows windows = BuildCalibrationWindows(set, 12, 50, 0.8, 3);
  ASSERT_GT(windows.size(), 20u);
  // Window frames are the 50 Hz file's even frames.
  const int T0 = (set.motions[0].num_frames() + 1) / 2;
  const int s0 = static_cast<int>(std::floor(0.8 * T0));
  EXPECT_EQ(windows.values[0].col(1), set.motions[0].values.col(2 * (s0 + 1)));
  PredictorModel model = LoadPredictorModel(testing::TestDataDir().parent_path().parent_path() /
                                            "models" / "p1_6d_paper.fsgp");
  model.calibration = {};
  CalibrationOptions options = TenJointOptions(1);
  options.widen_only = false;
  options.scale_mixture = false;  // ScaleMixtureSamplesCoverTheirShareOfTheFittingWindows
  const CalibrationCoverage before = CalcCalibrationCoverage(model, windows, options);
  model.calibration = FitModelCalibration(model, windows, options);
  ASSERT_EQ(model.calibration.feature_scale.size(), 50u);
  const CalibrationCoverage after = CalcCalibrationCoverage(model, windows, options);
  // The paper's likelihood over-covers the first step (gp-model.md 10): it needs shrinking.
  EXPECT_GT(before.feature[0], 0.98);
  EXPECT_LT(model.calibration.feature_scale[0], 0.7);
  for (int k : {0, 9, 24, 49}) {
    // On its own fitting windows the coverage is the quantile's up to ties and one value.
    EXPECT_NEAR(after.feature[k], 0.95, 0.005) << k;
    EXPECT_NEAR(after.position[k], 0.95, 0.01) << k;
    EXPECT_NEAR(after.position_frozen[k], 0.95, 0.01) << k;
  }
  // Per joint: each window counts every joint once, so the joints' mean is the pooled share; the
  // pooled factor leaves the joints apart (the hips, at the root, against the hands).
  ASSERT_EQ(after.position_by_joint.size(), options.joints.size());
  ASSERT_EQ(after.position_frozen_by_joint.size(), options.joints.size());
  // In the root's own frame the skeleton fixes the hips and the upper legs (joints 0 and 1,
  // options.joints[0] and [1]): no spread, nothing to cover, so they are not counted, and the
  // frozen factors bring the joints that move to 95 % (counted, they would leave them at
  // (0.95 * 10 - 2) / 8 = 0.9375).
  for (int k : {0, 9, 24, 49}) {
    EXPECT_TRUE(std::isnan(after.position_frozen_by_joint[0][k])) << k;
    EXPECT_TRUE(std::isnan(after.position_frozen_by_joint[1][k])) << k;
    double mean = 0.0, mean_frozen = 0.0, lo = 1.0, hi = 0.0;
    const double J = static_cast<double>(options.joints.size());
    for (std::size_t j = 0; j < options.joints.size(); ++j) {
      ASSERT_EQ(after.position_by_joint[j].size(), 50u);
      mean += after.position_by_joint[j][k] / J;
      if (j >= 2) mean_frozen += after.position_frozen_by_joint[j][k] / (J - 2);
      lo = std::min(lo, after.position_by_joint[j][k]);
      hi = std::max(hi, after.position_by_joint[j][k]);
    }
    EXPECT_NEAR(mean, after.position[k], 1e-12) << k;
    EXPECT_NEAR(mean_frozen, after.position_frozen[k], 1e-12) << k;
    EXPECT_NEAR(mean_frozen, 0.95, 0.01) << k;
    EXPECT_GT(hi - lo, 0.01) << k;
  }
  // Without the root's uncertainty and error the frozen factors differ from the root-applied ones.
  ASSERT_EQ(model.calibration.frozen_position_scale.size(), 50u);
  EXPECT_NE(model.calibration.frozen_position_scale[9], model.calibration.position_scale[9]);
  // Widen-only factors are max(1, the free ones).
  options.widen_only = true;
  PredictorModel plain = model;
  plain.calibration = {};
  const ModelCalibration widen = FitModelCalibration(plain, windows, options);
  for (int k = 0; k < 50; ++k) {
    EXPECT_EQ(widen.position_scale[k], std::max(1.0, model.calibration.position_scale[k])) << k;
    EXPECT_EQ(widen.feature_scale[k], model.calibration.feature_scale[k]) << k;
  }
}

TEST(CalibrationTest, CrossConformalFoldsPoolEachWindowAgainstItsOwnModel) {
  MotionSet set = Load50Hz("S1", ActionIs("walking"));
  const CalibrationWindows all = BuildCalibrationWindows(set, 12, 50, 0.8, 3);
  ASSERT_GT(all.size(), 20u);
  CalibrationWindows a, b;
  for (std::size_t w = 0; w < all.size(); ++w) {
    CalibrationWindows& half = w < all.size() / 2 ? a : b;
    half.values.push_back(all.values[w]);
    half.X_AH.push_back(all.X_AH[w]);
  }
  const auto models = testing::TestDataDir().parent_path().parent_path() / "models";
  const PredictorModel paper = LoadPredictorModel(models / "p1_6d_paper.fsgp");
  const PredictorModel learned = LoadPredictorModel(models / "p1_6d.fsgp");  // with its root
  CalibrationOptions options = TenJointOptions(2);
  options.widen_only = false;
  // Two folds of one model are the single fit on their windows together.
  const ModelCalibration single = FitModelCalibration(paper, all, options);
  const std::array<CalibrationFold, 2> same = {CalibrationFold{&paper, &a},
                                               CalibrationFold{&paper, &b}};
  const ModelCalibration pooled = FitModelCalibration(same, options);
  EXPECT_EQ(pooled.feature_scale, single.feature_scale);
  EXPECT_EQ(pooled.position_scale, single.position_scale);
  EXPECT_EQ(pooled.activity_edges, single.activity_edges);
  EXPECT_EQ(pooled.activity_position_scale, single.activity_position_scale);
  EXPECT_EQ(pooled.frozen_position_scale, single.frozen_position_scale);
  EXPECT_EQ(pooled.scale_mixture.wide, single.scale_mixture.wide);
  // Folds of two models: each window against its own fold's model, so that the one set of
  // factors covers 95 % of the two folds' joints together (and neither fold's alone).
  options.activity_bins = 1;
  options.scale_mixture = false;
  const std::array<CalibrationFold, 2> mixed = {CalibrationFold{&paper, &a},
                                                CalibrationFold{&learned, &b}};
  const ModelCalibration both = FitModelCalibration(mixed, options);
  PredictorModel paper_cal = paper, learned_cal = learned;
  paper_cal.calibration = both;
  learned_cal.calibration = both;
  const CalibrationCoverage cov_a = CalcCalibrationCoverage(paper_cal, a, options);
  const CalibrationCoverage cov_b = CalcCalibrationCoverage(learned_cal, b, options);
  const double na = static_cast<double>(a.size()), nb = static_cast<double>(b.size());
  for (int k : {0, 9, 24, 49}) {
    EXPECT_NEAR((na * cov_a.position[k] + nb * cov_b.position[k]) / (na + nb), 0.95, 0.01) << k;
    EXPECT_NEAR((na * cov_a.feature[k] + nb * cov_b.feature[k]) / (na + nb), 0.95, 0.005) << k;
  }
  EXPECT_NE(both.position_scale, FitModelCalibration(paper, a, options).position_scale);
  // What is refused.
  EXPECT_THROW(FitModelCalibration(std::span<const CalibrationFold>(), options),
               std::invalid_argument);
  PredictorModel other = paper;
  other.window.num_output_frames = 25;
  const std::array<CalibrationFold, 2> sizes = {CalibrationFold{&paper, &a},
                                                CalibrationFold{&other, &b}};
  EXPECT_THROW(FitModelCalibration(sizes, options), std::invalid_argument);
}

// The scale mixture: the samples' central 50 and 80 % intervals of the kept joints' coordinates
// cover their share of the fitting windows' truth, through the samplers and FK, which the fit
// only linearised. (Not under the sanitizers: 200 samples of 50 steps per window.)
TEST(CalibrationTest, ScaleMixtureSamplesCoverTheirShareOfTheFittingWindows) {
  MotionSet set = Load50Hz("S1", ActionIs("walking"));
  const CalibrationWindows windows = BuildCalibrationWindows(set, 12, 50, 0.8, 3);
  PredictorModel model = LoadPredictorModel(testing::TestDataDir().parent_path().parent_path() /
                                            "models" / "p1_6d_paper.fsgp");
  model.calibration = {};
  CalibrationOptions options;
  options.widen_only = false;
  options.activity_bins = 1;
  options.frozen_root = false;
  model.calibration = FitModelCalibration(model, windows, options);
  ASSERT_EQ(model.calibration.scale_mixture.weight.size(), 50u);
  const MotionPredictor predictor(model);
  const Skeleton& skeleton = H36mSkeleton();
  for (int k : {9, 49}) {
    double inside50 = 0.0, inside80 = 0.0, count = 0.0;
    for (std::size_t w = 0; w < windows.size(); w += 2) {
      const Forecast f = predictor.CalcForecast(windows.values[w].leftCols(12));
      const PositionTrajectories s =
          predictor.SamplePositions(f, {200, SamplingMode::kCoherent, w});
      const Eigen::Matrix3Xd truth =
          CalcJointPositionsFromArchiveFrame(skeleton, windows.values[w].col(12 + k));
      for (int j : KeptJoints()) {
        for (int c = 0; c < 3; ++c) {
          std::vector<double> v;
          for (const auto& sample : s.p_HJ) v.push_back(sample[k](c, j));
          std::sort(v.begin(), v.end());
          auto at = [&](double q) { return v[static_cast<std::size_t>(q * (v.size() - 1))]; };
          if (at(0.9) - at(0.1) < 1e-9) continue;  // the hips: fixed
          const double y = truth(c, j);
          inside50 += (y >= at(0.25) && y <= at(0.75)) ? 1.0 : 0.0;
          inside80 += (y >= at(0.1) && y <= at(0.9)) ? 1.0 : 0.0;
          count += 1.0;
        }
      }
    }
    EXPECT_NEAR(inside50 / count, 0.5, 0.06) << "step " << k + 1;
    EXPECT_NEAR(inside80 / count, 0.8, 0.05) << "step " << k + 1;
  }
}

TEST(CalibrationTest, ScaleMixtureFitRecoversAKnownMixtureAndMatchesTheQuantiles) {
  const ScaleMixtureStep fit = FitScaleMixture(DrawAbsMixture(0.6, 0.4, 1.5, 200000, 1));
  EXPECT_NEAR(fit.weight, 0.6, 0.03);
  EXPECT_NEAR(fit.narrow, 0.4, 0.03);
  EXPECT_NEAR(fit.wide, 1.5, 0.05);
  // One Gaussian: the fit's quantiles are the data's (narrow = wide, or a weight of 0 or 1).
  const std::vector<double> gauss = DrawAbsMixture(1.0, 1.3, 1.3, 100000, 2);
  const ScaleMixtureStep one = FitScaleMixture(gauss);
  const std::vector<double> back = DrawAbsMixture(one.weight, one.narrow, one.wide, 200000, 3);
  for (double q : {0.5, 0.8, 0.95}) {
    EXPECT_NEAR(SortedQuantile(back, q), SortedQuantile(gauss, q), 0.02 * SortedQuantile(gauss, q))
        << q;
  }
  EXPECT_LE(one.narrow, one.wide);
  EXPECT_THROW(FitScaleMixture({1.0, 2.0}), std::invalid_argument);
}

TEST(CalibrationTest, BodyActivityIsTheRmsJointSpeedInTheRootFrame) {
  const Skeleton& skeleton = H36mSkeleton();
  Eigen::MatrixXd still = Eigen::MatrixXd::Zero(99, 12);
  EXPECT_EQ(CalcBodyActivity(still), 0.0);
  // The root's own motion (translation, heading) is not body activity.
  Eigen::MatrixXd root_only = still;
  for (int i = 0; i < 12; ++i) {
    root_only(0, i) = 40.0 * i;  // mm
    root_only(4, i) = 0.1 * i;   // heading, rad
  }
  EXPECT_NEAR(CalcBodyActivity(root_only), 0.0, 1e-12);
  // One shoulder swinging at a constant rate: every kept joint below it moves, by the FK.
  Eigen::MatrixXd swing = still;
  const int shoulder = 25;
  for (int i = 0; i < 12; ++i) swing(3 + 3 * shoulder + 2, i) = 0.05 * i;
  double sum = 0.0;
  for (int i = 1; i < 12; ++i) {
    const Eigen::Matrix3Xd a = CalcJointPositionsFromArchiveFrame(skeleton, swing.col(i - 1));
    const Eigen::Matrix3Xd b = CalcJointPositionsFromArchiveFrame(skeleton, swing.col(i));
    for (int j : KeptJoints()) sum += (b.col(j) - a.col(j)).squaredNorm();
  }
  const double expected = std::sqrt(sum / (16.0 * 11.0)) / 0.04;
  EXPECT_GT(expected, 0.01);
  EXPECT_NEAR(CalcBodyActivity(swing), expected, 1e-12 * expected);
  // A walker's window is more active than a person phoning.
  const Motion walk =
      DownsampleTo25Hz(ReadMotion(testing::DataRoot(), SequenceId{"S9", "walking", 1}));
  const Motion phone =
      DownsampleTo25Hz(ReadMotion(testing::DataRoot(), SequenceId{"S9", "phoning", 1}));
  EXPECT_GT(CalcBodyActivity(walk.values.middleCols(100, 12)),
            2.0 * CalcBodyActivity(phone.values.middleCols(100, 12)));
  EXPECT_THROW(CalcBodyActivity(still.leftCols(1)), std::invalid_argument);
}

// The feature factors per activity bin: every bin's own windows are covered at 95 %, a still
// person's spread shrinks further than a walker's, and the forecast carries its window's bin.
TEST(CalibrationTest, ActivityFeatureBinsCoverTheirShareOfTheirOwnWindows) {
  const CalibrationWindows windows = WalkingAndPhoningWindows();
  PredictorModel model = UncalibratedPaperModel();
  const MotionPredictor raw(model);
  CalibrationOptions options = TenJointOptions(2);
  options.frozen_root = false;
  model.calibration = FitModelCalibration(model, windows, options);
  const ModelCalibration& c = model.calibration;
  ASSERT_EQ(c.activity_feature_scale.size(), 2u);
  ASSERT_EQ(c.activity_scale_mixture.size(), 2u);
  std::array<CalibrationWindows, 2> by_bin;
  for (std::size_t w = 0; w < windows.size(); ++w) {
    const int b = c.ActivityBin(CalcBodyActivity(windows.values[w].leftCols(12)));
    ASSERT_GE(b, 0);
    by_bin[b].values.push_back(windows.values[w]);
    by_bin[b].X_AH.push_back(windows.X_AH[w]);
  }
  const MotionPredictor calibrated(model);
  for (int b = 0; b < 2; ++b) {
    ASSERT_GT(by_bin[b].size(), 5u);
    const CalibrationCoverage cov = CalcCalibrationCoverage(model, by_bin[b], options);
    for (int k : {0, 9, 24, 49}) {
      EXPECT_NEAR(cov.feature[k], 0.95, 0.006) << "bin " << b << " step " << k + 1;
      EXPECT_NEAR(cov.position[k], 0.95, 0.015) << "bin " << b << " step " << k + 1;
    }
    // The forecast's spread is the raw one times the bin's factor; the mean is unchanged.
    const Eigen::MatrixXd past = by_bin[b].values[0].leftCols(12);
    const Forecast f0 = raw.CalcForecast(past), f = calibrated.CalcForecast(past);
    EXPECT_EQ(f.mean, f0.mean);
    const Eigen::MatrixXd v0 = f0.CalcMarginalVariance(), v = f.CalcMarginalVariance();
    for (int k : {0, 24, 49}) {
      EXPECT_NEAR(std::sqrt(v(k, 5) / v0(k, 5)), c.activity_feature_scale[b][k], 1e-9) << k;
    }
    EXPECT_EQ(f.mixture.narrow, c.activity_scale_mixture[b].narrow);
  }
  for (int k : {0, 9, 24, 49}) {
    // The pooled quantile lies between the bins' (and the bins differ: they are worth having).
    const double lo = std::min(c.activity_feature_scale[0][k], c.activity_feature_scale[1][k]);
    const double hi = std::max(c.activity_feature_scale[0][k], c.activity_feature_scale[1][k]);
    EXPECT_LE(lo, c.feature_scale[k]) << k;
    EXPECT_GE(hi, c.feature_scale[k]) << k;
    EXPECT_GT(hi / lo, 1.1) << k;
  }
  // Without feature bins the factors are one per step, as in format 4.
  options.activity_features = false;
  PredictorModel plain = model;
  plain.calibration = {};
  const ModelCalibration positions_only = FitModelCalibration(plain, windows, options);
  EXPECT_TRUE(positions_only.activity_feature_scale.empty());
  EXPECT_TRUE(positions_only.activity_scale_mixture.empty());
  EXPECT_EQ(positions_only.feature_scale, c.feature_scale);
  EXPECT_EQ(positions_only.activity_edges, c.activity_edges);
}

TEST(CalibrationTest, ActivityBinsCoverTheirShareOfTheirOwnWindows) {
  const CalibrationWindows windows = WalkingAndPhoningWindows();
  PredictorModel model = UncalibratedPaperModel();
  CalibrationOptions options = TenJointOptions(2);
  options.scale_mixture = false;
  model.calibration = FitModelCalibration(model, windows, options);
  const ModelCalibration& c = model.calibration;
  ASSERT_EQ(c.activity_edges.size(), 1u);
  ASSERT_EQ(c.activity_position_scale.size(), 2u);
  // The edge is the median window activity.
  int below = 0;
  for (std::size_t w = 0; w < windows.size(); ++w)
    below += CalcBodyActivity(windows.values[w].leftCols(12)) < c.activity_edges[0] ? 1 : 0;
  EXPECT_NEAR(below, windows.size() / 2.0, 1.0);
  const CalibrationCoverage after = CalcCalibrationCoverage(model, windows, options);
  ASSERT_EQ(after.position_by_activity.size(), 2u);
  for (int k : {0, 9, 24, 49}) {
    for (int b = 0; b < 2; ++b) EXPECT_NEAR(after.position_by_activity[b][k], 0.95, 0.015) << k;
    // A still person's spheres shrink further than a walker's.
    EXPECT_LT(c.activity_position_scale[0][k], c.activity_position_scale[1][k]) << k;
  }
}

}  // namespace
}  // namespace foresight
