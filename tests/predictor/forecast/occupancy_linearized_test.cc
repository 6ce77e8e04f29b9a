// Tests MotionPredictor::CalcOccupancyLinearized and CalcJointPositionJacobian
// (predictor/src/forecast/forecast.cc): the analytic Jacobian against central differences for
// every representation, the occupancy as exactly J diag(var) Jᵀ about the FK of the mean, and
// how far the linearisation departs from many samples of the shipped P1 model on real windows.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "common/test_util.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/forecast.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {
namespace {

std::filesystem::path P1ModelPath() {
  return testing::TestDataDir().parent_path().parent_path() / "models" / "p1_6d.fsgp";
}

const MotionPredictor& P1Predictor() {
  static const MotionPredictor predictor(LoadPredictorModel(P1ModelPath()));
  return predictor;
}

const Motion& S9Walking() {
  static const Motion m =
      DownsampleTo25Hz(ReadMotion(testing::DataRoot(), SequenceId{"S9", "walking", 1}));
  return m;
}

// The features of a forecast's mean at step t (0-based), pruned features at their constants.
Eigen::VectorXd MeanFeatures(const FeatureNormalization& norm, const Forecast& f, int t) {
  Eigen::VectorXd features = norm.feature_mean;
  for (int g = 0; g < norm.num_groups(); ++g) features(norm.active[g]) = f.mean(t, g);
  return features;
}

Eigen::MatrixXd CentralDifferenceJacobian(const FeatureNormalization& norm,
                                          const Eigen::VectorXd& features, double h) {
  KinematicsData data(H36mSkeleton());
  Eigen::MatrixXd J(3 * kNumJoints, norm.num_groups());
  for (int g = 0; g < norm.num_groups(); ++g) {
    Eigen::VectorXd x = features;
    x(norm.active[g]) += h;
    const Eigen::Matrix3Xd plus =
        CalcJointPositionsFromFeatures(H36mSkeleton(), norm.representation, x, &data);
    x(norm.active[g]) -= 2.0 * h;
    const Eigen::Matrix3Xd minus =
        CalcJointPositionsFromFeatures(H36mSkeleton(), norm.representation, x, &data);
    J.col(g) = (plus - minus).reshaped() / (2.0 * h);
  }
  return J;
}

// The moving joints of the position metrics: KeptJoints() without the hips, which sit at fixed
// points (root rotation identity) and have zero spread.
std::vector<int> MovingKeptJoints() {
  std::vector<int> joints;
  for (int j : KeptJoints()) {
    if (j != 1 && j != 6) joints.push_back(j);
  }
  return joints;
}

// The rounding floor of a PSD check: eigenvalues of a 3 x 3 matrix are exact to ~eps |c|.
bool IsSymmetricPsd(const Eigen::Matrix3d& c) {
  return c == c.transpose() &&
         Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(c).eigenvalues().minCoeff() >=
             -1e-14 * c.norm();
}

TEST(LinearizedOccupancyTest, SixDJacobianMatchesCentralDifferences) {
  const MotionPredictor& predictor = P1Predictor();
  const FeatureNormalization& norm = predictor.model().norm;
  ASSERT_EQ(norm.representation, Representation::kSixD);
  // A real frame (orthonormal 6D) and forecast means, whose two columns are neither unit nor
  // orthogonal: there the Gram-Schmidt tangents differ from those of a rotation matrix.
  const Eigen::MatrixXd past = S9Walking().values.middleCols(400, 12);
  const Forecast f = predictor.CalcForecast(past);
  std::vector<Eigen::VectorXd> points = {EncodeFeatures(norm.representation, past.col(11)),
                                         MeanFeatures(norm, f, 0), MeanFeatures(norm, f, 49)};
  for (std::size_t n = 0; n < points.size(); ++n) {
    const Eigen::MatrixXd J = CalcJointPositionJacobian(norm, points[n]);
    const Eigen::MatrixXd J_fd = CentralDifferenceJacobian(norm, points[n], 1e-6);
    // Truncation h² |p'''| ~ 1e-12 and rounding 1e-16 / h ~ 1e-10 m per unit, against entries
    // up to ~0.5 m per unit.
    EXPECT_TRUE(testing::CompareMatrices(J, J_fd, 1e-8)) << "point " << n;
    std::printf("6d point %zu: max |J - J_fd| = %.1e\n", n, (J - J_fd).cwiseAbs().maxCoeff());
    EXPECT_GT(J.cwiseAbs().maxCoeff(), 0.1);
  }
}

TEST(LinearizedOccupancyTest, QuaternionAndExpmapJacobiansMatchCentralDifferences) {
  MotionSet set;
  set.motions.push_back(S9Walking());
  const Eigen::VectorXd values = S9Walking().values.col(300);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (const Representation rep : {Representation::kQuaternion, Representation::kExpmap}) {
    const FeatureNormalization norm = CalcFeatureNormalization(rep, set);
    Eigen::VectorXd features = EncodeFeatures(rep, values);
    // Off the unit sphere (quaternions) and away from the frame: a forecast mean is neither.
    for (int g = 0; g < norm.num_groups(); ++g) features(norm.active[g]) += 0.05 * normal(rng);
    if (rep == Representation::kQuaternion) features *= 1.2;
    const Eigen::MatrixXd J = CalcJointPositionJacobian(norm, features);
    const Eigen::MatrixXd J_fd = CentralDifferenceJacobian(norm, features, 1e-6);
    // Exp-maps are decoded with MA's eps, the tangent is the exact map's: O(1e-7) apart.
    const double tol = rep == Representation::kExpmap ? 1e-6 : 1e-8;
    EXPECT_TRUE(testing::CompareMatrices(J, J_fd, tol)) << RepresentationToString(rep);
    std::printf("%s: max |J - J_fd| = %.1e\n", RepresentationToString(rep).c_str(),
                (J - J_fd).cwiseAbs().maxCoeff());
    EXPECT_GT(J.cwiseAbs().maxCoeff(), 0.1);
  }
}

TEST(LinearizedOccupancyTest, IsTheJacobianSandwichAboutTheMean) {
  const MotionPredictor& predictor = P1Predictor();
  const FeatureNormalization& norm = predictor.model().norm;
  const Eigen::MatrixXd past = S9Walking().values.middleCols(700, 12);
  const Forecast f = predictor.CalcForecast(past);
  const Occupancy occ = predictor.CalcOccupancyLinearized(f, past.col(11));
  ASSERT_EQ(occ.num_steps(), 50);
  EXPECT_EQ(occ.mean_p_HJ[0], CalcJointPositionsFromArchiveFrame(H36mSkeleton(), past.col(11)));
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_EQ(occ.cov_p_HJ[0][j], Eigen::Matrix3d::Zero());
    EXPECT_EQ(occ.sigma_p_HJ[0].col(j), Eigen::Vector3d::Zero());
  }
  KinematicsData data(H36mSkeleton());
  for (int t : {0, 9, 24, 49}) {
    const Eigen::VectorXd x = MeanFeatures(norm, f, t);
    EXPECT_TRUE(testing::CompareMatrices(
        occ.mean_p_HJ[t + 1],
        CalcJointPositionsFromFeatures(H36mSkeleton(), norm.representation, x, &data), 1e-14));
    Eigen::VectorXd var(norm.num_groups());
    for (int g = 0; g < norm.num_groups(); ++g) var(g) = f.CalcCovariance(g)(t, t);
    const Eigen::MatrixXd J = CalcJointPositionJacobian(norm, x);
    const Eigen::MatrixXd cov = J * var.asDiagonal() * J.transpose();
    for (int j = 0; j < kNumJoints; ++j) {
      const Eigen::Matrix3d& c = occ.cov_p_HJ[t + 1][j];
      EXPECT_TRUE(testing::CompareMatrices(c, cov.block<3, 3>(3 * j, 3 * j), 1e-15))
          << "step " << t + 1 << " joint " << j;
      EXPECT_TRUE(IsSymmetricPsd(c));
      EXPECT_EQ(occ.sigma_p_HJ[t + 1].col(j), c.diagonal().cwiseSqrt());
    }
  }
  // The hips do not move (root rotation identity); the hands do.
  EXPECT_EQ(occ.sigma_p_HJ[50].col(1), Eigen::Vector3d::Zero());
  EXPECT_GT(occ.sigma_p_HJ[50].col(19).maxCoeff(), 0.01);
}

TEST(LinearizedOccupancyTest, RejectsForecastsOfAnotherModelAndBadFrames) {
  const MotionPredictor& predictor = P1Predictor();
  const Eigen::MatrixXd past = S9Walking().values.middleCols(100, 12);
  const Forecast f = predictor.CalcForecast(past);
  Forecast other = f;
  other.num_groups = f.num_groups - 1;
  EXPECT_THROW(predictor.CalcOccupancyLinearized(other, past.col(11)), std::invalid_argument);
  EXPECT_THROW(predictor.CalcOccupancyLinearized(f, past.col(11).head(98)), std::invalid_argument);
  EXPECT_THROW(CalcJointPositionJacobian(predictor.model().norm, Eigen::VectorXd::Zero(185)),
               std::invalid_argument);
}

// Linearised against 4000 coherent samples of the shipped P1 model on real S9 and S11 windows.
// Compared per joint in units of the sampled max-axis sigma (CalcRadius95's), since the 6D
// forecasts are wide from step 1 on (~85 mm on the feet). The bands are those measured on 200
// P1 test windows (DISABLED_CoverageOnP1TestWindows) plus a margin for the sampling error of
// 4000 samples (~1 % on a sigma): radius ratio 0.93-1.10 over steps 1-10 and 0.90-1.39 over
// 1-50, mean offset at most 0.35 and 0.74 sigma. The linearisation is wider at far steps
// (Gram-Schmidt and the bones bound what samples reach; tangents do not) and its mean mostly
// lies further out than the sampled one (in 80-90 % of joints and steps on S9 walking: the
// samples' mean is pulled inwards, a second-order effect).
TEST(LinearizedOccupancyTest, AgreesWithManySamplesOfTheP1Model) {
  const MotionPredictor& predictor = P1Predictor();
  const Motion s11 =
      DownsampleTo25Hz(ReadMotion(testing::DataRoot(), SequenceId{"S11", "discussion", 1}));
  const std::vector<Eigen::MatrixXd> windows = {S9Walking().values.middleCols(400, 12),
                                                s11.values.middleCols(500, 12)};
  const SamplingOptions options{4000, SamplingMode::kCoherent, 5};
  for (std::size_t w = 0; w < windows.size(); ++w) {
    const Eigen::MatrixXd& past = windows[w];
    const Forecast f = predictor.CalcForecast(past);
    const Occupancy lin = predictor.CalcOccupancyLinearized(f, past.col(11));
    const Occupancy mc = predictor.CalcOccupancy(f, past.col(11), options);
    ASSERT_EQ(lin.num_steps(), mc.num_steps());
    EXPECT_EQ(lin.mean_p_HJ[0], mc.mean_p_HJ[0]);
    EXPECT_EQ(lin.sigma_p_HJ[0], mc.sigma_p_HJ[0]);
    // [steps 1-10, steps 1-50]: min and max radius ratio, max mean offset / sigma.
    std::array<double, 2> lo = {1e9, 1e9}, hi = {0.0, 0.0}, offset = {0.0, 0.0};
    for (int k = 1; k <= lin.num_steps(); ++k) {
      for (int j = 0; j < kNumJoints; ++j) EXPECT_TRUE(IsSymmetricPsd(lin.cov_p_HJ[k][j]));
      for (int j : MovingKeptJoints()) {
        const double s_mc = mc.sigma_p_HJ[k].col(j).maxCoeff();
        const double ratio = lin.sigma_p_HJ[k].col(j).maxCoeff() / s_mc;
        const double d = (lin.mean_p_HJ[k].col(j) - mc.mean_p_HJ[k].col(j)).norm() / s_mc;
        for (int h = 0; h < 2; ++h) {
          if (h == 0 && k > 10) continue;
          lo[h] = std::min(lo[h], ratio);
          hi[h] = std::max(hi[h], ratio);
          offset[h] = std::max(offset[h], d);
        }
      }
    }
    std::printf(
        "window %zu: radius ratio lin/mc in [%.3f, %.3f] (steps 1-10), [%.3f, %.3f] (1-50); "
        "mean offset <= %.3f, %.3f sigma\n",
        w, lo[0], hi[0], lo[1], hi[1], offset[0], offset[1]);
    EXPECT_GT(lo[0], 0.90) << "window " << w;
    EXPECT_LT(hi[0], 1.12) << "window " << w;
    EXPECT_LT(offset[0], 0.40) << "window " << w;
    EXPECT_GT(lo[1], 0.85) << "window " << w;
    EXPECT_LT(hi[1], 1.45) << "window " << w;
    EXPECT_LT(offset[1], 0.80) << "window " << w;
  }
}

// The measurement behind the bands above and the coverage in the report: per-coordinate
// coverage of mean +- 1.96 sigma of the true future positions, linearised against sampled
// Gaussians, on 200 P1 test windows; and, against 4000 samples, the spread of the radius ratio
// (max-axis sigma, what CalcRadius95 uses) and of the mean offset in sigmas.
//   build/tests/predictor_forecast_occupancy_linearized_test --gtest_filter='*Coverage*'
//   --gtest_also_run_disabled_tests
TEST(LinearizedOccupancyTest, DISABLED_CoverageOnP1TestWindows) {
  const MotionPredictor& predictor = P1Predictor();
  const MotionSet test = LoadMotions(testing::DataRoot(), TestSubjects(Protocol::kP1));
  const TestWindowSelection selection = SelectP1TestWindows(test);
  const int kWindows = 200, H = 12;
  const std::vector<int> steps = {1, 10, 25, 50};
  const std::vector<int> joints = MovingKeptJoints();
  const std::vector<int> sample_counts = {200, 4000};
  // hits[method][step]; method 0 linearised, then one per sample count (the last the reference).
  std::vector<std::vector<long>> hits(1 + sample_counts.size(), std::vector<long>(steps.size()));
  std::vector<double> seconds(1 + sample_counts.size(), 0.0);
  // Per (window, joint) at each reported step, against the last sample count.
  std::vector<std::vector<double>> radius_ratio(steps.size()), mean_offset(steps.size());
  std::vector<double> short_ratio, short_offset;  // steps 1..10
  std::vector<double> long_ratio, long_offset;    // steps 1..50
  long per_step = 0;
  for (int n = 0; n < kWindows; ++n) {
    const WindowRef& ref =
        selection.windows[static_cast<std::size_t>(n) * selection.num_windows() / kWindows];
    const Eigen::MatrixXd past = test.motions[ref.sequence].values.middleCols(ref.start, H);
    const Eigen::MatrixXd truth = TrueFutureValues(test, ref, selection.window);
    const Forecast f = predictor.CalcForecast(past);
    std::vector<Occupancy> occ;
    auto t0 = std::chrono::steady_clock::now();
    occ.push_back(predictor.CalcOccupancyLinearized(f, past.col(H - 1)));
    auto t1 = std::chrono::steady_clock::now();
    seconds[0] += std::chrono::duration<double>(t1 - t0).count();
    for (std::size_t s = 0; s < sample_counts.size(); ++s) {
      t0 = std::chrono::steady_clock::now();
      occ.push_back(
          predictor.CalcOccupancy(f, past.col(H - 1),
                                  SamplingOptions{sample_counts[s], SamplingMode::kCoherent,
                                                  static_cast<std::uint64_t>(n) + 1}));
      t1 = std::chrono::steady_clock::now();
      seconds[s + 1] += std::chrono::duration<double>(t1 - t0).count();
    }
    per_step += static_cast<long>(joints.size()) * 3;
    const Occupancy &lin = occ.front(), &ref_mc = occ.back();
    for (int k = 1; k <= 50; ++k) {
      for (int j : joints) {
        const double s_mc = ref_mc.sigma_p_HJ[k].col(j).maxCoeff();
        const double ratio = lin.sigma_p_HJ[k].col(j).maxCoeff() / s_mc;
        const double offset = (lin.mean_p_HJ[k].col(j) - ref_mc.mean_p_HJ[k].col(j)).norm() / s_mc;
        long_ratio.push_back(ratio);
        long_offset.push_back(offset);
        if (k <= 10) {
          short_ratio.push_back(ratio);
          short_offset.push_back(offset);
        }
        for (std::size_t i = 0; i < steps.size(); ++i) {
          if (steps[i] != k) continue;
          radius_ratio[i].push_back(ratio);
          mean_offset[i].push_back(offset);
        }
      }
    }
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const int k = steps[i];
      const Eigen::Matrix3Xd p =
          CalcJointPositionsFromArchiveFrame(H36mSkeleton(), truth.col(k - 1));
      for (std::size_t m = 0; m < occ.size(); ++m) {
        for (int j : joints) {
          for (int a = 0; a < 3; ++a) {
            const double z = std::abs(p(a, j) - occ[m].mean_p_HJ[k](a, j));
            hits[m][i] += z <= 1.96 * occ[m].sigma_p_HJ[k](a, j);
          }
        }
      }
    }
  }
  std::printf("95 %% per-coordinate coverage, %d P1 windows x %zu joints x 3 axes\n", kWindows,
              joints.size());
  std::printf("%-16s", "step");
  for (int k : steps) std::printf("%8d", k);
  std::printf("%14s\n", "ms/window");
  for (std::size_t m = 0; m < hits.size(); ++m) {
    const std::string name =
        m == 0 ? "linearised" : "sampled N=" + std::to_string(sample_counts[m - 1]);
    std::printf("%-16s", name.c_str());
    for (std::size_t i = 0; i < steps.size(); ++i) {
      std::printf("%8.3f", static_cast<double>(hits[m][i]) / per_step);
    }
    std::printf("%14.3f\n", 1e3 * seconds[m] / kWindows);
  }
  // min, 1 %, 50 %, 99 %, max of a set of values.
  const auto quantiles = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const auto q = [&](double p) { return v[static_cast<std::size_t>(p * (v.size() - 1))]; };
    char line[128];
    std::snprintf(line, sizeof line, "%7.3f %7.3f %7.3f %7.3f %7.3f", q(0.0), q(0.01), q(0.5),
                  q(0.99), q(1.0));
    return std::string(line);
  };
  std::printf("per (window, joint), linearised vs N=%d: min 1%% 50%% 99%% max\n",
              sample_counts.back());
  for (std::size_t i = 0; i < steps.size(); ++i) {
    std::printf("step %2d  radius ratio %s   |mean offset| / sigma %s\n", steps[i],
                quantiles(radius_ratio[i]).c_str(), quantiles(mean_offset[i]).c_str());
  }
  std::printf("steps 1-10  radius ratio %s   |mean offset| / sigma %s\n",
              quantiles(short_ratio).c_str(), quantiles(short_offset).c_str());
  std::printf("steps 1-50  radius ratio %s   |mean offset| / sigma %s\n",
              quantiles(long_ratio).c_str(), quantiles(long_offset).c_str());
}

}  // namespace
}  // namespace foresight
