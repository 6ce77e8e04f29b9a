// Implementation of foresight/predictor/forecast.h.
#include "foresight/predictor/forecast.h"

#include <array>
#include <cmath>

#include "foresight/predictor/error.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {

namespace {

PredictorModel Validated(PredictorModel model) {
  std::string error;
  FORESIGHT_THROW_UNLESS(model.IsValid(&error), error);
  return model;
}

// Decodes full feature vectors into joint positions without per-call allocation.
class FeatureKinematics {
 public:
  explicit FeatureKinematics(Representation rep)
      : rep_(rep), d_(RepresentationSize(rep)), data_(H36mSkeleton()) {
    R_PJ_.fill(Eigen::Matrix3d::Identity());
    is_static_.fill(false);
    for (int j : StaticJoints()) is_static_[j] = true;
  }
  const Eigen::Matrix3Xd& Calc(const double* features) {
    for (int j = 1; j < kNumJoints; ++j) {
      if (!is_static_[j]) R_PJ_[j] = DecodeRotation(rep_, features + (j - 1) * d_);
    }
    CalcForwardKinematics(H36mSkeleton(), R_PJ_, KinematicsOptions{}, &data_);
    return data_.p_HJ;
  }

 private:
  Representation rep_;
  int d_;
  KinematicsData data_;
  std::array<Eigen::Matrix3d, kNumJoints> R_PJ_;
  std::array<bool, kNumJoints> is_static_;
};

}  // namespace

Eigen::MatrixXd Forecast::CalcCovariance(int g) const {
  FORESIGHT_THROW_UNLESS(g >= 0 && g < num_groups, "group " + std::to_string(g));
  const auto P = psi.middleCols(static_cast<Eigen::Index>(g) * num_latents, num_latents);
  Eigen::MatrixXd cov = P * P.transpose();
  cov.diagonal() += noise_var.col(g);
  return cov;
}

std::string SamplingModeToString(SamplingMode mode) {
  return mode == SamplingMode::kCoherent ? "coherent" : "independent";
}

SamplingMode StringToSamplingMode(std::string_view name) {
  if (name == "coherent") return SamplingMode::kCoherent;
  if (name == "independent") return SamplingMode::kIndependent;
  throw InputError("unknown sampling mode '" + std::string(name) +
                   "'; expected 'coherent' or 'independent'");
}

bool SamplingOptions::IsValid(std::string* error) const {
  std::string e;
  if (num_samples < 1)
    e = "SamplingOptions::num_samples = " + std::to_string(num_samples) + "; must be >= 1";
  if (error != nullptr) *error = e;
  return e.empty();
}

double Occupancy::CalcRadius95(int k, int j, double kappa) const {
  FORESIGHT_THROW_UNLESS(k >= 0 && k < static_cast<int>(sigma_p_HJ.size()),
                         "step " + std::to_string(k));
  FORESIGHT_THROW_UNLESS(j >= 0 && j < sigma_p_HJ[k].cols(), "joint " + std::to_string(j));
  return kappa * sigma_p_HJ[k].col(j).maxCoeff();
}

MotionPredictor::MotionPredictor(PredictorModel model)
    : model_(Validated(std::move(model))), gp_(model_.params) {}

Forecast MotionPredictor::CalcForecast(const Eigen::Ref<const Eigen::MatrixXd>& past_values) const {
  const int H = num_input_frames();
  FORESIGHT_THROW_UNLESS(past_values.rows() == kArchiveValuesPerFrame && past_values.cols() == H,
                         "past_values is " + std::to_string(past_values.rows()) + " x " +
                             std::to_string(past_values.cols()) + ", expected 99 x " +
                             std::to_string(H));
  const Eigen::MatrixXd features = EncodeFeatures(model_.norm.representation, past_values);
  return CalcForecastNormalized(model_.norm.Normalize(features));
}

Forecast MotionPredictor::CalcForecastNormalized(
    const Eigen::Ref<const Eigen::MatrixXd>& input) const {
  const GpConfig& config = gp_.config();
  const int G = num_groups(), H = config.input_size, F = config.output_size, L = config.num_latents;
  FORESIGHT_THROW_UNLESS(input.rows() == G && input.cols() == H,
                         "input is " + std::to_string(input.rows()) + " x " +
                             std::to_string(input.cols()) + ", expected " + std::to_string(G) +
                             " x " + std::to_string(H));
  Forecast f;
  f.num_groups = G;
  f.num_steps = F;
  f.num_latents = L;
  f.mean.resize(F, G);
  f.psi.resize(F, static_cast<Eigen::Index>(L) * G);
  f.noise_var.resize(F, G);
  GpPrediction p(config);
  Eigen::VectorXd x(H);
  for (int g = 0; g < G; ++g) {
    x = input.row(g).transpose();
    gp_.Predict(g, x, &p);
    // De-normalise: feature = mean_g + std_g z.
    const double s = model_.norm.std(g);
    f.mean.col(g) = model_.norm.mean(g) + s * p.mean.array();
    f.psi.middleCols(static_cast<Eigen::Index>(g) * L, L) = s * p.psi;
    f.noise_var.col(g) = (s * s) * (p.noise_var.array() + p.jitter_y);
  }
  return f;
}

void MotionPredictor::SampleGroup(const Forecast& forecast, int g, SamplingMode mode,
                                  std::mt19937_64* rng, Eigen::Ref<Eigen::VectorXd> out) {
  const int F = forecast.num_steps, L = forecast.num_latents;
  FORESIGHT_THROW_UNLESS(g >= 0 && g < forecast.num_groups && out.size() == F);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto P = forecast.psi.middleCols(static_cast<Eigen::Index>(g) * L, L);
  if (mode == SamplingMode::kCoherent) {
    // All steps share the latent draw xi, which carries the temporal correlation (gp-model.md 3).
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 8, 1> xi(L);
    for (int l = 0; l < L; ++l) xi(l) = normal(*rng);
    out.noalias() = forecast.mean.col(g) + P * xi;
    for (int t = 0; t < F; ++t) out(t) += std::sqrt(forecast.noise_var(t, g)) * normal(*rng);
  } else {
    for (int t = 0; t < F; ++t) {
      const double sd = std::sqrt(P.row(t).squaredNorm() + forecast.noise_var(t, g));
      out(t) = forecast.mean(t, g) + sd * normal(*rng);
    }
  }
}

std::vector<Eigen::MatrixXd> MotionPredictor::SampleFeatures(const Forecast& forecast,
                                                             const SamplingOptions& options) const {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  FORESIGHT_THROW_UNLESS(forecast.num_groups == num_groups(), "forecast of another model");
  const int G = forecast.num_groups, F = forecast.num_steps;
  const FeatureNormalization& norm = model_.norm;
  std::mt19937_64 rng(options.seed);
  std::vector<Eigen::MatrixXd> samples(options.num_samples);
  Eigen::VectorXd y(F);
  for (auto& sample : samples) {
    sample = norm.feature_mean.replicate(1, F);
    for (int g = 0; g < G; ++g) {
      SampleGroup(forecast, g, options.mode, &rng, y);
      sample.row(norm.active[g]) = y.transpose();
    }
  }
  return samples;
}

PositionTrajectories MotionPredictor::SamplePositions(const Forecast& forecast,
                                                      const SamplingOptions& options) const {
  const std::vector<Eigen::MatrixXd> features = SampleFeatures(forecast, options);
  FeatureKinematics fk(model_.norm.representation);
  PositionTrajectories out;
  out.p_HJ.resize(features.size());
  for (std::size_t n = 0; n < features.size(); ++n) {
    out.p_HJ[n].resize(forecast.num_steps);
    for (int t = 0; t < forecast.num_steps; ++t)
      out.p_HJ[n][t] = fk.Calc(features[n].col(t).data());
  }
  return out;
}

Occupancy MotionPredictor::CalcOccupancy(const Forecast& forecast,
                                         const Eigen::Ref<const Eigen::VectorXd>& last_values,
                                         const SamplingOptions& options) const {
  const std::vector<Eigen::MatrixXd> features = SampleFeatures(forecast, options);
  const int F = forecast.num_steps, N = options.num_samples;
  Occupancy occ;
  occ.mean_p_HJ.assign(F + 1, Eigen::Matrix3Xd::Zero(3, kNumJoints));
  occ.sigma_p_HJ.assign(F + 1, Eigen::Matrix3Xd::Zero(3, kNumJoints));
  occ.cov_p_HJ.assign(F + 1, std::vector<Eigen::Matrix3d>(kNumJoints, Eigen::Matrix3d::Zero()));
  occ.mean_p_HJ[0] = CalcJointPositionsFromArchiveFrame(H36mSkeleton(), last_values);
  FeatureKinematics fk(model_.norm.representation);
  // Welford's update: sums of squares minus squared means would cancel catastrophically for
  // joints that barely move (the hips have zero spread).
  std::vector<std::vector<Eigen::Matrix3d>> m2(
      F, std::vector<Eigen::Matrix3d>(kNumJoints, Eigen::Matrix3d::Zero()));
  for (int n = 0; n < N; ++n) {
    for (int t = 0; t < F; ++t) {
      const Eigen::Matrix3Xd& p = fk.Calc(features[n].col(t).data());
      Eigen::Matrix3Xd& mean = occ.mean_p_HJ[t + 1];
      for (int j = 0; j < kNumJoints; ++j) {
        const Eigen::Vector3d delta = p.col(j) - mean.col(j);
        mean.col(j) += delta / (n + 1);
        m2[t][j].noalias() += delta * (p.col(j) - mean.col(j)).transpose();
      }
    }
  }
  for (int t = 0; t < F; ++t) {
    for (int j = 0; j < kNumJoints; ++j) {
      const Eigen::Matrix3d cov = 0.5 * (m2[t][j] + m2[t][j].transpose()) / N;
      occ.cov_p_HJ[t + 1][j] = cov;
      occ.sigma_p_HJ[t + 1].col(j) = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
    }
  }
  return occ;
}

}  // namespace foresight
