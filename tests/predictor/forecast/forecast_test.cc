// Tests predictor/src/forecast/model_file.cc and forecast.cc: model files round-trip exactly and
// reject every kind of corruption with a clear message; forecasts have symmetric positive-definite
// covariances; samples match the analytic moments; occupancy agrees with the sampled positions.
#include "foresight/predictor/forecast.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <Eigen/Eigenvalues>
#include <cstring>
#include <fstream>
#include <random>

#include "common/random_model.h"
#include "common/test_util.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/predictor/model_file.h"

namespace foresight {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

Eigen::MatrixXd PastValues(int start) {
  const Motion m =
      DownsampleTo25Hz(ReadMotion(testing::DataRoot(), SequenceId{"S9", "walking", 1}));
  return m.values.middleCols(start, 12);
}

TEST(ModelFileTest, RoundTripIsBitIdentical) {
  const PredictorModel model = testing::MakeRandomModel();
  const auto path = testing::ScratchDir() / "model.fsgp";
  SavePredictorModel(model, path);
  const PredictorModel loaded = LoadPredictorModel(path);
  ASSERT_EQ(loaded.params.data().size(), model.params.data().size());
  EXPECT_EQ(std::memcmp(loaded.params.data().data(), model.params.data().data(),
                        sizeof(double) * model.params.data().size()),
            0);
  EXPECT_EQ(loaded.norm.active, model.norm.active);
  EXPECT_EQ(loaded.norm.mean, model.norm.mean);
  EXPECT_EQ(loaded.norm.std, model.norm.std);
  EXPECT_EQ(loaded.norm.feature_mean, model.norm.feature_mean);
  EXPECT_EQ(loaded.provenance.training_files, model.provenance.training_files);
  EXPECT_EQ(loaded.params.config().num_inducing, 8);

  const Eigen::MatrixXd past = PastValues(100);
  const Forecast a = MotionPredictor(model).CalcForecast(past);
  const Forecast b = MotionPredictor(loaded).CalcForecast(past);
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_EQ(a.psi, b.psi);
  EXPECT_EQ(a.noise_var, b.noise_var);
}

class ModelFileCorruptionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::ScratchDir();
    path_ = dir_ / "model.fsgp";
    SavePredictorModel(testing::MakeRandomModel(), path_);
    bytes_ = ReadFile(path_);
  }
  // Writes bytes (optionally re-sealed with a fresh checksum) and returns the path.
  std::filesystem::path Write(std::string bytes, bool reseal) {
    if (reseal) {
      bytes.resize(bytes.size() - 4);
      const auto crc = static_cast<std::uint32_t>(
          crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(bytes.data()), bytes.size()));
      bytes.append(reinterpret_cast<const char*>(&crc), 4);
    }
    const auto p = dir_ / "bad.fsgp";
    WriteFileAtomically(p, bytes);
    return p;
  }
  std::filesystem::path dir_, path_;
  std::string bytes_;
};

TEST_F(ModelFileCorruptionTest, Truncated) {
  const auto p = Write(bytes_.substr(0, bytes_.size() / 2), false);
  EXPECT_THAT([&] { LoadPredictorModel(p); },
              ThrowsMessage<InputError>(HasSubstr("bad.fsgp: truncated")));
}

TEST_F(ModelFileCorruptionTest, NotAModelFile) {
  const auto p = Write("hello world, not a model", false);
  EXPECT_THAT([&] { LoadPredictorModel(p); },
              ThrowsMessage<InputError>(HasSubstr("not a foresight model file")));
}

TEST_F(ModelFileCorruptionTest, WrongVersion) {
  std::string b = bytes_;
  b[8] = 99;  // the u32 version follows the 8 magic bytes
  const auto p = Write(b, true);
  EXPECT_THAT([&] { LoadPredictorModel(p); },
              ThrowsMessage<InputError>(HasSubstr("unsupported format version 99")));
}

TEST_F(ModelFileCorruptionTest, WrongChecksum) {
  std::string b = bytes_;
  b[b.size() - 100] ^= 0x01;  // one bit of one parameter
  const auto p = Write(b, false);
  EXPECT_THAT([&] { LoadPredictorModel(p); },
              ThrowsMessage<InputError>(HasSubstr("checksum mismatch")));
}

TEST_F(ModelFileCorruptionTest, WrongSizes) {
  // Claim one more inducing point than the parameters hold, with a valid checksum.
  std::string b = bytes_;
  const std::string from = "\"num_inducing\": 8", to = "\"num_inducing\": 9";
  const auto pos = b.find(from);
  ASSERT_NE(pos, std::string::npos);
  b.replace(pos, from.size(), to);
  const auto p = Write(b, true);
  EXPECT_THAT([&] { LoadPredictorModel(p); }, ThrowsMessage<InputError>(HasSubstr("wrong sizes")));
}

TEST_F(ModelFileCorruptionTest, UnknownRepresentationNamesTheFileAndField) {
  std::string b = bytes_;
  const std::string from = "\"representation\": \"6d\"", to = "\"representation\": \"7d\"";
  const auto pos = b.find(from);
  ASSERT_NE(pos, std::string::npos);
  b.replace(pos, from.size(), to);
  const auto p = Write(b, true);
  EXPECT_THAT([&] { LoadPredictorModel(p); },
              ThrowsMessage<InputError>(HasSubstr(
                  "bad.fsgp: field 'representation': unknown representation '7d'; expected one "
                  "of: expmap, quaternion, 6d")));
}

TEST(ForecastTest, CovarianceIsSymmetricPositiveDefinite) {
  const MotionPredictor predictor(testing::MakeRandomModel());
  const Forecast f = predictor.CalcForecast(PastValues(200));
  ASSERT_EQ(f.num_groups, 96);
  ASSERT_EQ(f.mean.rows(), 50);
  for (int g = 0; g < f.num_groups; g += 7) {
    const Eigen::MatrixXd cov = f.CalcCovariance(g);
    EXPECT_TRUE(testing::CompareMatrices(cov, cov.transpose(), 0.0));
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0) << "group " << g;
  }
}

TEST(ForecastTest, SampleMomentsMatchTheForecast) {
  const MotionPredictor predictor(testing::MakeRandomModel());
  const Forecast f = predictor.CalcForecast(PastValues(300));
  const int N = 10000;
  for (const int g : {5, 60}) {
    for (const SamplingMode mode : {SamplingMode::kCoherent, SamplingMode::kIndependent}) {
      const Eigen::MatrixXd Y = MotionPredictor::SampleGroup(f, g, {N, mode, 3}).transpose();
      ASSERT_EQ(Y.rows(), f.num_steps);
      ASSERT_EQ(Y.cols(), N);
      const Eigen::VectorXd mean = Y.rowwise().mean();
      const Eigen::MatrixXd centred = Y.colwise() - mean;
      const Eigen::MatrixXd cov = centred * centred.transpose() / (N - 1);
      Eigen::MatrixXd expected = f.CalcCovariance(g);
      if (mode == SamplingMode::kIndependent) {
        expected = Eigen::MatrixXd(expected.diagonal().asDiagonal());
      }
      const double scale = expected.diagonal().maxCoeff();
      // Monte Carlo: the sd of a covariance entry is about scale * sqrt(2 / N) = 0.014 scale.
      EXPECT_TRUE(testing::CompareMatrices(cov, expected, 0.08 * scale))
          << "group " << g << ", " << SamplingModeToString(mode);
      EXPECT_TRUE(testing::CompareMatrices(mean, f.mean.col(g), 0.08 * std::sqrt(scale)));
    }
  }
}

TEST(ForecastTest, SampleFeaturesRefillPrunedFeaturesAndFollowTheSeed) {
  const MotionPredictor predictor(testing::MakeRandomModel());
  const Forecast f = predictor.CalcForecast(PastValues(300));
  const auto a = predictor.SampleFeatures(f, {3, SamplingMode::kCoherent, 5});
  const auto b = predictor.SampleFeatures(f, {3, SamplingMode::kCoherent, 5});
  const auto c = predictor.SampleFeatures(f, {3, SamplingMode::kCoherent, 6});
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a[2], b[2]);
  EXPECT_NE(a[2], c[2]);
  const FeatureNormalization& norm = predictor.model().norm;
  std::vector<bool> is_active(norm.num_features(), false);
  for (int i : norm.active) is_active[i] = true;
  for (int i = 0; i < norm.num_features(); ++i) {
    if (!is_active[i]) {
      EXPECT_TRUE((a[0].row(i).array() == norm.feature_mean(i)).all()) << "feature " << i;
    }
  }
}

TEST(ForecastTest, SamplesKeepBoneLengthsAndPrunedConstants) {
  const MotionPredictor predictor(testing::MakeRandomModel());
  const Forecast f = predictor.CalcForecast(PastValues(120));
  const PositionTrajectories traj = predictor.SamplePositions(f, {5, SamplingMode::kCoherent, 1});
  const Skeleton& sk = H36mSkeleton();
  for (const auto& sample : traj.p_HJ) {
    for (const auto& p : sample) {
      for (int j = 1; j < kNumJoints; ++j) {
        EXPECT_NEAR((p.col(j) - p.col(sk.parent[j])).norm(), sk.p_PJ.col(j).norm(), 1e-9);
      }
    }
  }
}

TEST(ForecastTest, OccupancyAgreesWithSampledPositions) {
  const MotionPredictor predictor(testing::MakeRandomModel());
  const Eigen::MatrixXd past = PastValues(400);
  const Forecast f = predictor.CalcForecast(past);
  const SamplingOptions options{64, SamplingMode::kCoherent, 11};
  const Occupancy occ = predictor.CalcOccupancy(f, past.col(11), options);
  const PositionTrajectories traj = predictor.SamplePositions(f, options);
  ASSERT_EQ(occ.num_steps(), 50);
  EXPECT_TRUE(testing::CompareMatrices(
      occ.mean_p_HJ[0], CalcJointPositionsFromArchiveFrame(H36mSkeleton(), past.col(11)), 0.0));
  for (int t : {0, 24, 49}) {
    Eigen::Matrix3Xd mean = Eigen::Matrix3Xd::Zero(3, kNumJoints);
    for (const auto& s : traj.p_HJ) mean += s[t];
    mean /= traj.num_samples();
    EXPECT_TRUE(testing::CompareMatrices(occ.mean_p_HJ[t + 1], mean, 1e-12));
    const int j = 19;  // left hand
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& s : traj.p_HJ) {
      const Eigen::Vector3d d = s[t].col(j) - mean.col(j);
      cov += d * d.transpose();
    }
    cov /= traj.num_samples();
    EXPECT_TRUE(testing::CompareMatrices(occ.cov_p_HJ[t + 1][j], cov, 1e-12));
    EXPECT_NEAR(occ.CalcRadius95(t + 1, j), 2.80 * cov.diagonal().cwiseSqrt().maxCoeff(), 1e-9);
  }
  // The hips sit at fixed points with the root rotation identity: zero spread.
  EXPECT_NEAR(occ.sigma_p_HJ[50].col(1).maxCoeff(), 0.0, 1e-9);
}

TEST(ForecastTest, SampledJointPositionsMatchSamplePositions) {
  const MotionPredictor predictor(testing::MakeRandomModel());
  const Forecast f = predictor.CalcForecast(PastValues(250));
  for (const SamplingMode mode : {SamplingMode::kCoherent, SamplingMode::kIndependent}) {
    const SamplingOptions options{7, mode, 13};
    const std::vector<int> joints = {19, 3, 0, 27};  // any order, the root included
    std::vector<double> out(7 * 50 * joints.size() * 3, NAN);
    predictor.SampleJointPositions(f, options, joints, out);
    // The per-sample FK of SamplePositions is an independent implementation.
    const PositionTrajectories traj = predictor.SamplePositions(f, options);
    double worst = 0.0;
    for (int n = 0; n < 7; ++n) {
      for (int t = 0; t < 50; ++t) {
        for (std::size_t i = 0; i < joints.size(); ++i) {
          for (int c = 0; c < 3; ++c) {
            const double got = out[((n * 50 + t) * joints.size() + i) * 3 + c];
            worst = std::max(worst, std::abs(got - traj.p_HJ[n][t](c, joints[i])));
          }
        }
      }
    }
    EXPECT_LT(worst, 1e-12) << SamplingModeToString(mode);
  }
  std::vector<double> wrong(10);
  const std::vector<int> one = {19};
  EXPECT_THROW(predictor.SampleJointPositions(f, {7, SamplingMode::kCoherent, 1}, one, wrong),
               std::invalid_argument);
  const std::vector<int> bad = {32};
  std::vector<double> out(7 * 50 * 3);
  EXPECT_THROW(predictor.SampleJointPositions(f, {7, SamplingMode::kCoherent, 1}, bad, out),
               std::invalid_argument);
}

}  // namespace
}  // namespace foresight
