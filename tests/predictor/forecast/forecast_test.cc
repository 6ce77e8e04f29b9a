// Tests predictor/src/forecast/model_file.cc and forecast.cc: model files round-trip exactly and
// reject every kind of corruption with a clear message; forecasts have symmetric positive-definite
// covariances; samples match the analytic moments; occupancy agrees with the sampled positions.
#include "foresight/predictor/forecast.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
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
  for (int noise_rank : {0, 3}) {
    SCOPED_TRACE("noise rank " + std::to_string(noise_rank));
    const PredictorModel model = testing::MakeRandomModel(12, 50, 7, noise_rank);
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
    EXPECT_EQ(loaded.params.config().noise_rank, noise_rank);

    const Eigen::MatrixXd past = PastValues(100);
    const Forecast a = MotionPredictor(model).CalcForecast(past);
    const Forecast b = MotionPredictor(loaded).CalcForecast(past);
    EXPECT_EQ(a.mean, b.mean);
    EXPECT_EQ(a.psi, b.psi);
    EXPECT_EQ(a.noise_var, b.noise_var);
    EXPECT_EQ(a.num_factors, 3 + noise_rank);
  }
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
  // The file with its JSON header edited by `edit` (the header length and the checksum made to
  // match), so that only the edit is wrong. Layout: 8 magic bytes, u32 version, u64 header
  // length, the header, then the parameters and the checksum.
  std::filesystem::path WriteWithHeader(const std::function<void(nlohmann::json&)>& edit) {
    constexpr std::size_t kLengthAt = 8 + 4, kHeaderAt = kLengthAt + 8;
    std::uint64_t length = 0;
    std::memcpy(&length, bytes_.data() + kLengthAt, sizeof length);
    nlohmann::json header = nlohmann::json::parse(bytes_.substr(kHeaderAt, length));
    edit(header);
    const std::string text = header.dump(1);
    const std::uint64_t new_length = text.size();
    std::string b = bytes_.substr(0, kLengthAt);
    b.append(reinterpret_cast<const char*>(&new_length), sizeof new_length);
    b += text;
    b += bytes_.substr(kHeaderAt + length);
    return Write(b, true);
  }
  // The message LoadPredictorModel throws for p ("" if it loads).
  static std::string LoadError(const std::filesystem::path& p) {
    try {
      LoadPredictorModel(p);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  std::filesystem::path dir_, path_;
  std::string bytes_;
};

TEST_F(ModelFileCorruptionTest, UnchangedHeaderRewrittenStillLoads) {
  // The control for the header edits below: re-serialising the header changes nothing.
  const auto p = WriteWithHeader([](nlohmann::json&) {});
  EXPECT_EQ(LoadError(p), "");
  const PredictorModel a = LoadPredictorModel(path_), b = LoadPredictorModel(p);
  EXPECT_EQ(a.params.data(), b.params.data());
  EXPECT_EQ(a.norm.mean, b.norm.mean);
}

TEST_F(ModelFileCorruptionTest, TrailingBytes) {
  const auto p = Write(bytes_ + "abc", false);
  EXPECT_THAT(LoadError(p), HasSubstr("bad.fsgp: 3 unexpected bytes after the checksum"));
}

TEST_F(ModelFileCorruptionTest, HeaderThatIsNotJson) {
  // The header's first byte '{' becomes '[' : the length and the checksum still match.
  std::string b = bytes_;
  ASSERT_EQ(b[8 + 4 + 8], '{');
  b[8 + 4 + 8] = '[';
  EXPECT_THAT(LoadError(Write(b, true)), HasSubstr("bad.fsgp: bad JSON header: "));
  // A header length beyond the end of the file.
  b = bytes_;
  const std::uint64_t huge = std::uint64_t{1} << 40;
  std::memcpy(b.data() + 8 + 4, &huge, sizeof huge);
  EXPECT_THAT(LoadError(Write(b, true)), HasSubstr("bad.fsgp: truncated: JSON header needs"));
}

TEST_F(ModelFileCorruptionTest, MissingFields) {
  for (const char* key : {"config", "num_groups", "representation", "active", "norm_mean",
                          "norm_std", "feature_mean", "window", "provenance", "calibration"}) {
    SCOPED_TRACE(key);
    const auto p = WriteWithHeader([&](nlohmann::json& h) {
      ASSERT_TRUE(h.contains(key));
      h.erase(key);
    });
    EXPECT_THAT(LoadError(p), HasSubstr("bad.fsgp: missing field '" + std::string(key) + "'"));
  }
  const auto p = WriteWithHeader([](nlohmann::json& h) { h["window"].erase("stride"); });
  EXPECT_THAT(LoadError(p), HasSubstr("bad.fsgp: missing field 'window.stride'"));
  const auto q = WriteWithHeader([](nlohmann::json& h) { h["config"].erase("num_latents"); });
  EXPECT_THAT(LoadError(q), HasSubstr("bad.fsgp: missing field 'config.num_latents'"));
}

TEST_F(ModelFileCorruptionTest, WrongTypes) {
  auto error_with = [&](const std::function<void(nlohmann::json&)>& edit) {
    return LoadError(WriteWithHeader(edit));
  };
  EXPECT_THAT(error_with([](nlohmann::json& h) { h["num_groups"] = "96"; }),
              HasSubstr("bad.fsgp: field 'num_groups' must hold whole numbers in range, found "
                        "\"96\""));
  EXPECT_THAT(error_with([](nlohmann::json& h) { h["window"]["stride"] = 1.5; }),
              HasSubstr("bad.fsgp: field 'window.stride' must hold whole numbers in range, found "
                        "1.5"));
  EXPECT_THAT(error_with([](nlohmann::json& h) { h["config"]["num_inducing"] = -8.0; }),
              HasSubstr("bad.fsgp: field 'config.num_inducing' must hold whole numbers"));
  EXPECT_THAT(error_with([](nlohmann::json& h) { h["representation"] = 6; }),
              HasSubstr("bad.fsgp: field 'representation' has the wrong type (number)"));
  EXPECT_THAT(error_with([](nlohmann::json& h) { h["norm_std"] = "wide"; }),
              HasSubstr("bad.fsgp: field 'norm_std' has the wrong type (string)"));
  EXPECT_THAT(error_with([](nlohmann::json& h) { h["norm_mean"][0] = "x"; }),
              HasSubstr("bad.fsgp: field 'norm_mean' has the wrong type (array)"));
  EXPECT_THAT(error_with([](nlohmann::json& h) { h["window"] = 12; }),
              HasSubstr("bad.fsgp: missing field 'window.num_input_frames'"));
  // One entry fewer than the representation needs.
  EXPECT_THAT(error_with([](nlohmann::json& h) { h["feature_mean"].erase(0); }),
              HasSubstr("bad.fsgp: wrong sizes: feature_mean has "));
}

TEST_F(ModelFileCorruptionTest, NanOrInfParameters) {
  // The parameters end right before the 4-byte checksum; one of them becomes NaN, then +inf,
  // with a valid checksum.
  for (const double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    SCOPED_TRACE(bad);
    std::string b = bytes_;
    std::memcpy(b.data() + b.size() - 4 - 3 * sizeof(double), &bad, sizeof bad);
    EXPECT_THAT(LoadError(Write(b, true)), HasSubstr("bad.fsgp: parameters hold NaN or Inf"));
  }
  // In the header JSON has no NaN: nlohmann writes it as null, which a number field refuses...
  EXPECT_THAT(LoadError(WriteWithHeader([](nlohmann::json& h) { h["norm_mean"][3] = nullptr; })),
              HasSubstr("bad.fsgp: field 'norm_mean' has the wrong type (array)"));
  EXPECT_THAT(LoadError(WriteWithHeader([](nlohmann::json& h) { h["norm_std"][3] = 0.0; })),
              HasSubstr("bad.fsgp: wrong sizes: FeatureNormalization::std[3] = 0.000000; must be "
                        "finite and > 0"));
  // ... except the one that may be NaN: the best validation NLL of a run without validation.
  const auto p =
      WriteWithHeader([](nlohmann::json& h) { h["provenance"]["best_val_nll"] = nullptr; });
  ASSERT_EQ(LoadError(p), "");
  EXPECT_TRUE(std::isnan(LoadPredictorModel(p).provenance.best_val_nll));
}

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

// A body with low-rank noise: each group's forecast covariance is its GP's predictive covariance
// psi psiᵀ + UUᵀ + diag(τ) + ε_y I (GpPrediction::CovY, built there from the parameters), scaled
// by the group's normalisation variance; and the steps are correlated by U beyond the latents.
TEST(ForecastTest, LowRankNoiseIsInTheForecastCovariance) {
  const PredictorModel model = testing::MakeRandomModel(12, 50, 7, 3);
  const MotionPredictor predictor(model);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01;
  const Eigen::MatrixXd input =
      Eigen::MatrixXd::NullaryExpr(predictor.num_groups(), 12, [&] { return n01(rng); });
  const Forecast f = predictor.CalcForecastNormalized(input);
  ASSERT_EQ(f.num_factors, 6);
  ASSERT_EQ(f.psi.cols(), 6 * f.num_groups);
  const GpPredictor gp(model.params);
  GpPrediction p(model.params.config());
  double max_noise_correlation = 0.0;
  for (int g = 0; g < f.num_groups; g += 11) {
    gp.Predict(g, input.row(g).transpose(), &p);
    const double var = model.norm.std(g) * model.norm.std(g);
    EXPECT_TRUE(testing::CompareMatricesRelative(f.CalcCovariance(g), var * p.CovY(), 1e-12)) << g;
    EXPECT_TRUE(testing::CompareMatricesRelative(f.CalcMarginalVariance().col(g),
                                                 var * p.CovY().diagonal(), 1e-12));
    const Eigen::MatrixXd noise = p.CovY() - p.CovF();
    max_noise_correlation = std::max(
        max_noise_correlation, std::abs(noise(10, 40)) / std::sqrt(noise(10, 10) * noise(40, 40)));
  }
  EXPECT_GT(max_noise_correlation, 0.3);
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

// Monte Carlo with a fixed seed, N = 50 000 draws per group and mode. The sample variance along
// a fixed direction has a relative standard error of sqrt(2 / N) = 0.0063: along every
// eigenvector of the forecast covariance and along every step (the marginals) it must lie within
// 3 % (4.7 standard errors), so a covariance 5 % too large or too small in any of these
// directions fails (7.9 standard errors off). After whitening with the forecast covariance
// (L^-1 Y, L L^T = Sigma) the sample correlations have a standard error of 1 / sqrt(N) = 0.0045:
// within 0.025 (5.6 standard errors; 1225 pairs). The mean: every step within 4.7 standard errors.
// The draws come from the forecast of groups 5 and 60 alone (every group is sampled on its own,
// so this is the same sampler at 1/48 of the cost of drawing all 96 groups).
TEST(ForecastTest, SampleMomentsMatchTheForecast) {
  for (int noise_rank : {0, 3}) {
    SCOPED_TRACE("noise rank " + std::to_string(noise_rank));
    const MotionPredictor predictor(testing::MakeRandomModel(12, 50, 7, noise_rank));
    const Forecast full = predictor.CalcForecast(PastValues(300));
    const std::vector<int> groups = {5, 60};
    Forecast f = full;
    f.num_groups = static_cast<int>(groups.size());
    f.mean.resize(full.num_steps, f.num_groups);
    f.noise_var.resize(full.num_steps, f.num_groups);
    f.psi.resize(full.num_steps, static_cast<Eigen::Index>(full.num_factors) * f.num_groups);
    for (int k = 0; k < f.num_groups; ++k) {
      f.mean.col(k) = full.mean.col(groups[k]);
      f.noise_var.col(k) = full.noise_var.col(groups[k]);
      f.psi.middleCols(k * full.num_factors, full.num_factors) =
          full.psi.middleCols(groups[k] * full.num_factors, full.num_factors);
      ASSERT_EQ(f.CalcCovariance(k), full.CalcCovariance(groups[k]));
    }
    const int N = 50000;
    const double kVarianceTolerance = 0.03, kCorrelationTolerance = 0.025, kMeanZ = 4.7;
    for (int g = 0; g < f.num_groups; ++g) {
      for (const SamplingMode mode : {SamplingMode::kCoherent, SamplingMode::kIndependent}) {
        SCOPED_TRACE("group " + std::to_string(groups[g]) + ", " + SamplingModeToString(mode));
        const Eigen::MatrixXd Y = MotionPredictor::SampleGroup(f, g, {N, mode, 3}).transpose();
        ASSERT_EQ(Y.rows(), f.num_steps);
        ASSERT_EQ(Y.cols(), N);
        Eigen::MatrixXd expected = f.CalcCovariance(g);
        if (mode == SamplingMode::kIndependent) {
          expected = Eigen::MatrixXd(expected.diagonal().asDiagonal());
        }
        const Eigen::VectorXd mean = Y.rowwise().mean();
        const Eigen::VectorXd z_mean =
            (mean - f.mean.col(g)).cwiseQuotient((expected.diagonal() / N).cwiseSqrt());
        EXPECT_LT(z_mean.cwiseAbs().maxCoeff(), kMeanZ);
        const Eigen::MatrixXd centred = Y.colwise() - mean;
        const Eigen::MatrixXd cov = centred * centred.transpose() / (N - 1);
        // The relative error of the sample variance along each row of `directions`.
        auto worst_variance_error = [&](const Eigen::MatrixXd& directions) {
          const Eigen::VectorXd sample = (directions * cov * directions.transpose()).diagonal();
          const Eigen::VectorXd exact = (directions * expected * directions.transpose()).diagonal();
          return (sample.cwiseQuotient(exact).array() - 1.0).abs().maxCoeff();
        };
        const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(expected);
        ASSERT_GT(eig.eigenvalues().minCoeff(), 0.0);
        EXPECT_LT(worst_variance_error(eig.eigenvectors().transpose()), kVarianceTolerance);
        const Eigen::MatrixXd identity = Eigen::MatrixXd::Identity(f.num_steps, f.num_steps);
        EXPECT_LT(worst_variance_error(identity), kVarianceTolerance);
        // L^-1 cov L^-T.
        const Eigen::LLT<Eigen::MatrixXd> llt(expected);
        ASSERT_EQ(llt.info(), Eigen::Success);
        const Eigen::MatrixXd half = llt.matrixL().solve(cov);
        Eigen::MatrixXd correlation = llt.matrixL().solve(half.transpose());
        EXPECT_LT((correlation.diagonal().array() - 1.0).abs().maxCoeff(), kVarianceTolerance);
        correlation.diagonal().setZero();
        EXPECT_LT(correlation.cwiseAbs().maxCoeff(), kCorrelationTolerance);
      }
    }
  }
}

// The scale mixture multiplies each sample's deviation by its step's narrow or wide factor, the
// normals staying those of the seed without it; one uniform per sample decides at every step.
TEST(ForecastTest, ScaleMixtureMultipliesEachSamplesDeviation) {
  const MotionPredictor predictor(testing::MakeRandomModel());
  const Forecast plain = predictor.CalcForecast(PastValues(300));
  Forecast mixed = plain;
  const int F = plain.num_steps;
  for (int k = 0; k < F; ++k) {
    mixed.mixture.weight.push_back(0.2 + 0.6 * k / (F - 1));  // rising with the step
    mixed.mixture.narrow.push_back(0.4);
    mixed.mixture.wide.push_back(1.5 + 0.01 * k);
  }
  const int N = 4000, g = 7;
  const SamplingOptions options{N, SamplingMode::kCoherent, 11};
  const Eigen::MatrixXd a = MotionPredictor::SampleGroup(plain, g, options);  // N x F
  const Eigen::MatrixXd b = MotionPredictor::SampleGroup(mixed, g, options);
  std::vector<int> narrow_count(F, 0);
  for (int n = 0; n < N; ++n) {
    bool was_narrow = false;
    for (int k = 0; k < F; ++k) {
      const double ratio = (b(n, k) - plain.mean(k, g)) / (a(n, k) - plain.mean(k, g));
      const bool narrow = std::abs(ratio - 0.4) < 1e-9;
      EXPECT_TRUE(narrow || std::abs(ratio - mixed.mixture.wide[k]) < 1e-9)
          << "sample " << n << " step " << k << " ratio " << ratio;
      // The weights rise with the step, so a sample once narrow stays narrow.
      EXPECT_TRUE(narrow || !was_narrow) << "sample " << n << " step " << k;
      was_narrow = narrow;
      narrow_count[k] += narrow ? 1 : 0;
    }
  }
  for (int k : {0, 25, 49}) {
    const double w = mixed.mixture.weight[k];
    EXPECT_NEAR(narrow_count[k] / static_cast<double>(N), w, 4.0 * std::sqrt(w * (1 - w) / N));
  }
  // The Gaussian's moments are unchanged.
  EXPECT_EQ(mixed.CalcMarginalVariance(), plain.CalcMarginalVariance());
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
  // A scale mixture reshapes the samples, not the Gaussian summary the regions are fitted on.
  Forecast mixed = f;
  mixed.mixture = {std::vector<double>(50, 0.6), std::vector<double>(50, 0.4),
                   std::vector<double>(50, 1.8)};
  const Occupancy same = predictor.CalcOccupancy(mixed, past.col(11), options);
  EXPECT_EQ(same.cov_p_HJ[25][19], occ.cov_p_HJ[25][19]);
  EXPECT_NE(predictor.SamplePositions(mixed, options).p_HJ[3][24], traj.p_HJ[3][24]);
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
