// Implementation of foresight/predictor/forecast.h.
#include "foresight/predictor/forecast.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include "foresight/predictor/calibration.h"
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
  const auto P = psi.middleCols(static_cast<Eigen::Index>(g) * num_factors, num_factors);
  // One triangle, mirrored: a plain GEMM with FMA need not give a bit-symmetric result.
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(num_steps, num_steps);
  cov.selfadjointView<Eigen::Lower>().rankUpdate(P);
  cov.triangularView<Eigen::StrictlyUpper>() = cov.transpose();
  cov.diagonal() += noise_var.col(g);
  return cov;
}

Eigen::MatrixXd Forecast::CalcMarginalVariance() const {
  Eigen::MatrixXd var(num_steps, num_groups);
  for (int g = 0; g < num_groups; ++g) {
    const auto P = psi.middleCols(static_cast<Eigen::Index>(g) * num_factors, num_factors);
    var.col(g) = P.rowwise().squaredNorm() + noise_var.col(g);
  }
  return var;
}

void ScaleOccupancySpread(std::span<const double> scale, Occupancy* occupancy) {
  for (int k = 1; k <= occupancy->num_steps() && k <= static_cast<int>(scale.size()); ++k) {
    occupancy->sigma_p_HJ[k] *= scale[k - 1];
    for (auto& cov : occupancy->cov_p_HJ[k]) cov *= scale[k - 1] * scale[k - 1];
  }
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
  // The activity only where the forecast's own factors depend on it (not the spheres').
  const ModelCalibration& c = model_.calibration;
  const bool binned = !c.activity_feature_scale.empty() || !c.activity_scale_mixture.empty();
  return CalcForecastNormalized(
      model_.norm.Normalize(features),
      binned ? CalcBodyActivity(past_values) : std::numeric_limits<double>::quiet_NaN());
}

Forecast MotionPredictor::CalcForecastNormalized(const Eigen::Ref<const Eigen::MatrixXd>& input,
                                                 double activity) const {
  const GpConfig& config = gp_.config();
  const int G = num_groups(), H = config.input_size, F = config.output_size, L = config.num_latents,
            K = L + config.noise_rank;
  FORESIGHT_THROW_UNLESS(input.rows() == G && input.cols() == H,
                         "input is " + std::to_string(input.rows()) + " x " +
                             std::to_string(input.cols()) + ", expected " + std::to_string(G) +
                             " x " + std::to_string(H));
  Forecast f;
  f.num_groups = G;
  f.num_steps = F;
  f.num_factors = K;
  f.mean.resize(F, G);
  f.psi.resize(F, static_cast<Eigen::Index>(K) * G);
  f.noise_var.resize(F, G);
  GpPrediction p(config);
  Eigen::VectorXd x(H);
  for (int g = 0; g < G; ++g) {
    x = input.row(g).transpose();
    gp_.Predict(g, x, &p);
    // De-normalise: feature = mean_g + std_g z.
    const double s = model_.norm.std(g);
    f.mean.col(g) = model_.norm.mean(g) + s * p.mean.array();
    f.psi.middleCols(static_cast<Eigen::Index>(g) * K, L) = s * p.psi;
    if (K > L) f.psi.middleCols(static_cast<Eigen::Index>(g) * K + L, K - L) = s * p.noise_factor;
    f.noise_var.col(g) = (s * s) * (p.noise_var.array() + p.jitter_y);
  }
  // The model's per-step calibration scales every group's standard deviation at step k.
  const std::span<const double> scale = model_.calibration.FeatureScale(activity);
  for (int k = 0; k < static_cast<int>(scale.size()) && k < F; ++k) {
    f.psi.row(k) *= scale[k];
    f.noise_var.row(k) *= scale[k] * scale[k];
  }
  f.mixture = model_.calibration.Mixture(activity);
  return f;
}

namespace {

// Draws samples of every group of one forecast one step at a time, all N samples together.
// A draw is y_t = mean_t + sum_l psi_tl xi_l + sd_t eps_t with sd = sqrt(D) (coherent), or
// y_t = mean_t + sd_t eps_t with the marginal sd (independent). The generator first gives the
// latents xi of every sample and group (coherent only; N x L per group, groups in order), then
// per step the N step normals of group 0, group 1, ... A step's draws are one contiguous
// (N x G) block that stays in cache while forward kinematics consumes it: materialising all
// (N x F x G) draws first cost more in page faults than the sampling itself.
class StepSampler {
 public:
  StepSampler(const Forecast& forecast, const SamplingOptions& options)
      : f_(forecast), options_(Validated(options)), rng_(options.seed) {
    const int F = f_.num_steps, L = f_.num_factors, G = f_.num_groups;
    sd_.resize(F, G);
    for (int g = 0; g < G; ++g) {
      const auto P = f_.psi.middleCols(static_cast<Eigen::Index>(g) * L, L);
      if (coherent()) {
        sd_.col(g) = f_.noise_var.col(g).cwiseSqrt();
      } else {
        sd_.col(g) = (P.rowwise().squaredNorm() + f_.noise_var.col(g)).cwiseSqrt();
      }
    }
    if (coherent()) {
      // All steps share the latent draw xi, which carries the temporal correlation (gp-model.md 3).
      xi_.resize(options_.num_samples, static_cast<Eigen::Index>(L) * G);
      rng_.Fill(xi_.data(), xi_.size());
    }
    if (!f_.mixture.empty()) {
      // Its own stream: the normals stay those of the same seed without the mixture.
      FORESIGHT_THROW_UNLESS(static_cast<int>(f_.mixture.weight.size()) == F,
                             "scale mixture of " + std::to_string(f_.mixture.weight.size()) +
                                 " steps for a forecast of " + std::to_string(F));
      Xoshiro256 uniform(SplitMix64(options_.seed ^ kMixtureStream));
      u_.resize(options_.num_samples);
      for (double& u : u_) u = uniform.NextOpenUnit();
    }
  }

  // The draws of step t (0-based; steps must come in order 0, 1, ...): out (N x G).
  void Draw(int t, Eigen::MatrixXd* out) {
    FORESIGHT_DEMAND(t == next_step_ && t < f_.num_steps);
    ++next_step_;
    const int L = f_.num_factors, G = f_.num_groups;
    out->resize(options_.num_samples, G);
    rng_.Fill(out->data(), out->size());
    for (int g = 0; g < G; ++g) {
      auto y = out->col(g).array();
      y = y * sd_(t, g) + f_.mean(t, g);
      if (coherent()) {
        // L axpys: a GEMV call per group and step costs more than the arithmetic (L = 3).
        const Eigen::Index c = static_cast<Eigen::Index>(g) * L;
        for (int l = 0; l < L; ++l) y += f_.psi(t, c + l) * xi_.col(c + l).array();
      }
    }
    if (!f_.mixture.empty()) {
      multiplier_.resize(options_.num_samples);
      for (int n = 0; n < options_.num_samples; ++n)
        multiplier_[n] = f_.mixture.Multiplier(t, u_[n]);
      for (int g = 0; g < G; ++g) {
        auto y = out->col(g).array();
        y = f_.mean(t, g) + (y - f_.mean(t, g)) * multiplier_.array();
      }
    }
  }

 private:
  static SamplingOptions Validated(const SamplingOptions& options) {
    std::string error;
    FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
    return options;
  }
  bool coherent() const { return options_.mode == SamplingMode::kCoherent; }

  const Forecast& f_;
  SamplingOptions options_;
  NormalRng rng_;
  Eigen::MatrixXd sd_;          // (F x G)
  Eigen::MatrixXd xi_;          // (N x L G) group g's latents in columns [gL, gL + L)
  std::vector<double> u_;       // (N) each sample's mixture draw
  Eigen::VectorXd multiplier_;  // (N) this step's mixture multipliers
  int next_step_ = 0;
  static constexpr std::uint64_t kMixtureStream = 0x6d69787475726531ULL;  // "mixture1"
};

}  // namespace

Eigen::MatrixXd MotionPredictor::SampleGroup(const Forecast& forecast, int g,
                                             const SamplingOptions& options) {
  FORESIGHT_THROW_UNLESS(g >= 0 && g < forecast.num_groups, "group " + std::to_string(g));
  StepSampler sampler(forecast, options);
  Eigen::MatrixXd block(options.num_samples, forecast.num_steps), step;
  for (int t = 0; t < forecast.num_steps; ++t) {
    sampler.Draw(t, &step);
    block.col(t) = step.col(g);
  }
  return block;
}

std::vector<Eigen::MatrixXd> MotionPredictor::SampleFeatures(const Forecast& forecast,
                                                             const SamplingOptions& options) const {
  FORESIGHT_THROW_UNLESS(forecast.num_groups == num_groups(), "forecast of another model");
  const int G = forecast.num_groups, F = forecast.num_steps, N = options.num_samples;
  const FeatureNormalization& norm = model_.norm;
  StepSampler sampler(forecast, options);
  std::vector<Eigen::MatrixXd> samples(N, norm.feature_mean.replicate(1, F));
  Eigen::MatrixXd step;
  for (int t = 0; t < F; ++t) {
    sampler.Draw(t, &step);
    // A few samples at a time: writing one value into each of N matrices in turn misses the
    // TLB on every write once N is in the hundreds.
    constexpr int kChunk = 32;
    for (int first = 0; first < N; first += kChunk) {
      const int last = std::min(N, first + kChunk);
      for (int g = 0; g < G; ++g) {
        const int row = norm.active[g];
        const double* y = step.col(g).data();
        for (int n = first; n < last; ++n) samples[n](row, t) = y[n];
      }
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

namespace internal {

// Structure-of-arrays forward kinematics over N samples at once: every rotation entry and
// position coordinate of a joint is an array over samples, so each operation is a vector loop.
// Static joints share their parent's rotation arrays and joints without children need no
// rotation at all, which halves the work on the H3.6M skeleton.
class BatchKinematics {
 public:
  BatchKinematics(Representation rep, int num_samples)
      : rep_(rep), n_(num_samples), G_(kNumJoints), p_(kNumJoints) {
    const Skeleton& sk = H36mSkeleton();
    std::array<bool, kNumJoints> is_static{}, has_child{};
    for (int j : StaticJoints()) is_static[j] = true;
    for (int j = 1; j < kNumJoints; ++j) has_child[sk.parent[j]] = true;
    rotation_of_[0] = 0;
    for (int j = 1; j < kNumJoints; ++j) {
      decode_[j] = !is_static[j] && has_child[j];
      // A joint whose rotation nobody reads may alias its parent's: it is never used.
      rotation_of_[j] = decode_[j] ? j : rotation_of_[sk.parent[j]];
    }
    for (int j = 0; j < kNumJoints; ++j) {
      if (rotation_of_[j] == j) {
        for (auto& a : G_[j]) a.resize(n_);
      }
      for (auto& a : p_[j]) a.resize(n_);
    }
    for (auto& a : r_) a.resize(n_);
    for (auto& a : c_) a.resize(n_);
    // The root: p = 0, R = I (the protocol's FK).
    for (int a = 0; a < 3; ++a) {
      p_[0][a].setZero();
      for (int b = 0; b < 3; ++b) G_[0][3 * a + b].setConstant(a == b ? 1.0 : 0.0);
    }
  }

  // Joint positions of every sample at one step. feature(f) returns a pointer to the N values
  // of feature f, valid until Calc returns.
  template <typename FeatureFn>
  void Calc(const FeatureFn& feature) {
    const Skeleton& sk = H36mSkeleton();
    for (int j = 1; j < kNumJoints; ++j) {
      const auto& GP = G_[rotation_of_[sk.parent[j]]];
      const auto& pP = p_[sk.parent[j]];
      const Eigen::Vector3d o = sk.p_PJ.col(j);
      for (int a = 0; a < 3; ++a) {
        p_[j][a] = pP[a] + o(0) * GP[3 * a] + o(1) * GP[3 * a + 1] + o(2) * GP[3 * a + 2];
      }
      if (!decode_[j]) continue;
      DecodeRotations(j, feature);  // R_PJ into r_ (row-major entries)
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          G_[j][3 * a + b] =
              GP[3 * a] * r_[b] + GP[3 * a + 1] * r_[3 + b] + GP[3 * a + 2] * r_[6 + b];
        }
      }
    }
  }
  const Eigen::ArrayXd& p(int joint, int axis) const { return p_[joint][axis]; }

 private:
  using ConstArrayMap = Eigen::Map<const Eigen::ArrayXd>;

  template <typename FeatureFn>
  void DecodeRotations(int j, const FeatureFn& feature) {
    const int d = RepresentationSize(rep_);
    if (rep_ == Representation::kSixD) {
      // SixDToRotation, vectorised: b1 = c1/|c1|, b2 = normalise(c2 - (b1.c2) b1), b3 = b1 x b2.
      const ConstArrayMap v0(feature((j - 1) * d), n_), v1(feature((j - 1) * d + 1), n_),
          v2(feature((j - 1) * d + 2), n_), v3(feature((j - 1) * d + 3), n_),
          v4(feature((j - 1) * d + 4), n_), v5(feature((j - 1) * d + 5), n_);
      auto &b1x = r_[0], &b1y = r_[3], &b1z = r_[6], &b2x = r_[1], &b2y = r_[4], &b2z = r_[7];
      c_[0] = (v0.square() + v2.square() + v4.square()).rsqrt();
      b1x = v0 * c_[0];
      b1y = v2 * c_[0];
      b1z = v4 * c_[0];
      c_[1] = b1x * v1 + b1y * v3 + b1z * v5;
      b2x = v1 - c_[1] * b1x;
      b2y = v3 - c_[1] * b1y;
      b2z = v5 - c_[1] * b1z;
      c_[0] = (b2x.square() + b2y.square() + b2z.square()).rsqrt();
      b2x *= c_[0];
      b2y *= c_[0];
      b2z *= c_[0];
      r_[2] = b1y * b2z - b1z * b2y;
      r_[5] = b1z * b2x - b1x * b2z;
      r_[8] = b1x * b2y - b1y * b2x;
      return;
    }
    std::array<const double*, 6> v{};
    for (int k = 0; k < d; ++k) v[k] = feature((j - 1) * d + k);
    double values[6];
    for (int n = 0; n < n_; ++n) {
      for (int k = 0; k < d; ++k) values[k] = v[k][n];
      const Eigen::Matrix3d R = DecodeRotation(rep_, values);
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) r_[3 * a + b](n) = R(a, b);
      }
    }
  }

  Representation rep_;
  int n_;
  std::vector<std::array<Eigen::ArrayXd, 9>> G_;  // (32) R_HJ entries, row-major, over samples
  std::vector<std::array<Eigen::ArrayXd, 3>> p_;  // (32) p_HJ coordinates over samples
  std::array<Eigen::ArrayXd, 9> r_;               // R_PJ entries of the joint being decoded
  std::array<Eigen::ArrayXd, 2> c_;               // scratch
  std::array<bool, kNumJoints> decode_{};         // whether joint j's rotation is computed
  std::array<int, kNumJoints> rotation_of_{};     // the joint whose G_ holds R_HJ of joint j
};

}  // namespace internal

void MotionPredictor::ForEachSampledStep(
    const Forecast& forecast, const SamplingOptions& options,
    const std::function<void(int, const internal::BatchKinematics&)>& visit) const {
  FORESIGHT_THROW_UNLESS(forecast.num_groups == num_groups(), "forecast of another model");
  const FeatureNormalization& norm = model_.norm;
  const int G = forecast.num_groups, F = forecast.num_steps;
  // The same draws as SampleFeatures(forecast, options), one step at a time.
  StepSampler sampler(forecast, options);
  const int N = options.num_samples;
  Eigen::MatrixXd draws;  // (N x G) of the current step
  std::vector<int> group_of(norm.num_features(), -1);
  for (int g = 0; g < G; ++g) group_of[norm.active[g]] = g;
  internal::BatchKinematics fk(norm.representation, N);
  std::vector<Eigen::ArrayXd> constants(norm.num_features());  // the pruned features' values
  for (int f = 0; f < norm.num_features(); ++f) {
    if (group_of[f] < 0) constants[f].setConstant(N, norm.feature_mean(f));
  }
  for (int t = 0; t < F; ++t) {
    sampler.Draw(t, &draws);
    fk.Calc([&](int f) {
      const int g = group_of[f];
      return g >= 0 ? draws.col(g).data() : constants[f].data();
    });
    visit(t, fk);
  }
}

Occupancy MotionPredictor::CalcOccupancy(const Forecast& forecast,
                                         const Eigen::Ref<const Eigen::VectorXd>& last_values,
                                         const SamplingOptions& options) const {
  if (!forecast.mixture.empty()) {
    Forecast gaussian = forecast;
    gaussian.mixture = {};
    return CalcOccupancy(gaussian, last_values, options);
  }
  const int F = forecast.num_steps, N = options.num_samples;
  Occupancy occ;
  occ.mean_p_HJ.assign(F + 1, Eigen::Matrix3Xd::Zero(3, kNumJoints));
  occ.sigma_p_HJ.assign(F + 1, Eigen::Matrix3Xd::Zero(3, kNumJoints));
  occ.cov_p_HJ.assign(F + 1, std::vector<Eigen::Matrix3d>(kNumJoints, Eigen::Matrix3d::Zero()));
  occ.mean_p_HJ[0] = CalcJointPositionsFromArchiveFrame(H36mSkeleton(), last_values);
  std::array<Eigen::ArrayXd, 3> centred;
  ForEachSampledStep(forecast, options, [&](int t, const internal::BatchKinematics& fk) {
    for (int j = 0; j < kNumJoints; ++j) {
      // Two passes (mean, then centred products): the hips barely move, and sums of squares
      // minus squared means would cancel catastrophically.
      for (int a = 0; a < 3; ++a) {
        const double mean = fk.p(j, a).mean();
        occ.mean_p_HJ[t + 1](a, j) = mean;
        centred[a] = fk.p(j, a) - mean;
      }
      Eigen::Matrix3d& cov = occ.cov_p_HJ[t + 1][j];
      for (int a = 0; a < 3; ++a) {
        for (int b = a; b < 3; ++b) cov(a, b) = cov(b, a) = (centred[a] * centred[b]).sum() / N;
      }
      occ.sigma_p_HJ[t + 1].col(j) = cov.diagonal().cwiseSqrt();
    }
  });
  return occ;
}

namespace {

// The local rotation R_PJ of one joint's d feature values, and its tangents: the rotation vector
// omega.col(k) (in P) with dR_PJ / dv_k = [omega.col(k)]x R_PJ. R is DecodeRotation's, so the
// linearisation point is the sampler's decoding of the same values.
void DecodeRotationTangents(Representation rep, const double* v, Eigen::Matrix3d* R,
                            Eigen::Matrix<double, 3, 6>* omega) {
  *R = DecodeRotation(rep, v);
  switch (rep) {
    case Representation::kSixD: {
      // Gram-Schmidt (SixDToRotation): b1 = c1 / n1, b2 = u / n2 with u = c2 - d b1, d = b1.c2.
      // Since db_i = omega x b_i, omega = (b3.db2) b1 - (b3.db1) b2 + (b2.db1) b3. c2 only turns
      // b2 (and b3) about b1; c1 tilts b1, and b2 follows about b1 by the -d/n2 of the tilt
      // towards b3 that keeps it orthogonal to b1.
      const Eigen::Vector3d c1(v[0], v[2], v[4]), c2(v[1], v[3], v[5]);
      const auto b1 = R->col(0), b2 = R->col(1), b3 = R->col(2);
      const double n1 = c1.norm(), d = b1.dot(c2), n2 = (c2 - d * b1).norm();
      for (int a = 0; a < 3; ++a) {
        omega->col(2 * a) = (-d * b3(a) / (n1 * n2)) * b1 - (b3(a) / n1) * b2 + (b2(a) / n1) * b3;
        omega->col(2 * a + 1) = (b3(a) / n2) * b1;
      }
      return;
    }
    case Representation::kQuaternion: {
      // R(q) = R(q / |q|), with dR Rᵀ = [2 vec(dq q*)]x for a unit q; the radial part of dq has
      // vec(q q*) = 0, so the normalisation only divides by |q|².
      const double w = v[0];
      const Eigen::Vector3d u(v[1], v[2], v[3]);
      const double s = 2.0 / (w * w + u.squaredNorm());
      omega->col(0) = -s * u;
      for (int a = 0; a < 3; ++a) {
        const Eigen::Vector3d e = Eigen::Vector3d::Unit(a);
        omega->col(a + 1) = s * (w * e + u.cross(e));
      }
      return;
    }
    case Representation::kExpmap: {
      // R = exp([phi]x) with phi = -r: dR Rᵀ = [J_l(phi) dphi]x, J_l the left Jacobian
      // I + beta [phi]x + gamma [phi]x², beta = (1 - cos t) / t², gamma = (t - sin t) / t³.
      const Eigen::Vector3d r(v[0], v[1], v[2]);
      const double t2 = r.squaredNorm(), t = std::sqrt(t2);
      double beta, gamma;
      if (t < 1e-2) {  // the series (next terms ~ t⁶ / 8!) against t - sin t's cancellation
        beta = 0.5 - t2 / 24.0 + t2 * t2 / 720.0;
        gamma = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0;
      } else {
        const double h = std::sin(0.5 * t) / t;
        beta = 2.0 * h * h;
        gamma = (t - std::sin(t)) / (t2 * t);
      }
      Eigen::Matrix3d K;        // [phi]x
      K << 0.0, r.z(), -r.y(),  //
          -r.z(), 0.0, r.x(),   //
          r.y(), -r.x(), 0.0;
      omega->leftCols<3>() = -(Eigen::Matrix3d::Identity() + beta * K + gamma * (K * K));
      return;
    }
  }
  FORESIGHT_THROW_UNLESS(false, "representation " + std::to_string(static_cast<int>(rep)) +
                                    " has no linearisation; use CalcOccupancy (samples)");
}

// FK at one feature vector with, for every active group g, the rotation vector w_H.col(g) (in
// H) by which a unit change of the group's feature turns the subtree of joint_[g]: a descendant
// J moves by w_H.col(g) x (p_HJ - p_H joint_[g]). Allocation-free after construction.
class LinearizedKinematics {
 public:
  explicit LinearizedKinematics(const FeatureNormalization& norm)
      : rep_(norm.representation),
        d_(RepresentationSize(norm.representation)),
        G_(norm.num_groups()),
        fk_(H36mSkeleton()),
        w_H_(3, norm.num_groups()) {
    const Skeleton& sk = H36mSkeleton();
    std::array<bool, kNumJoints> is_static{}, has_child{};
    for (int j : StaticJoints()) is_static[j] = true;
    for (int j = 1; j < kNumJoints; ++j) has_child[sk.parent[j]] = true;
    R_PJ_.fill(Eigen::Matrix3d::Identity());
    joint_.resize(G_);
    component_.resize(G_);
    for (int g = 0; g < G_; ++g) {
      joint_[g] = norm.active[g] / d_ + 1;
      component_[g] = norm.active[g] % d_;
    }
    for (int j = 1; j < kNumJoints; ++j) {
      // Static joints are the identity whatever their values; a leaf's rotation moves no joint.
      decode_[j] = !is_static[j];
      moves_[j] = !is_static[j] && has_child[j];
      for (int i = sk.parent[j]; i >= 0; i = sk.parent[i]) {
        if (moves_[i]) ancestors_[j].push_back(i);
      }
    }
  }

  void Calc(const Eigen::Ref<const Eigen::VectorXd>& features) {
    for (int j = 1; j < kNumJoints; ++j) {
      if (decode_[j]) {
        DecodeRotationTangents(rep_, features.data() + (j - 1) * d_, &R_PJ_[j], &omega_P_[j]);
      }
    }
    CalcForwardKinematics(H36mSkeleton(), R_PJ_, KinematicsOptions{}, &fk_);
    const Skeleton& sk = H36mSkeleton();
    for (int g = 0; g < G_; ++g) {
      const int j = joint_[g];
      if (moves_[j]) {
        w_H_.col(g) = fk_.R_HJ[sk.parent[j]] * omega_P_[j].col(component_[g]);
      } else {
        w_H_.col(g).setZero();
      }
    }
  }

  const Eigen::Matrix3Xd& p_HJ() const { return fk_.p_HJ; }
  const Eigen::Matrix3Xd& w_H() const { return w_H_; }  // (3 x G)
  int joint(int g) const { return joint_[g]; }
  // The joints above j whose rotations move j (nearest first).
  const std::vector<int>& ancestors(int j) const { return ancestors_[j]; }
  bool moves(int j) const { return moves_[j]; }

 private:
  Representation rep_;
  int d_, G_;
  KinematicsData fk_;
  Eigen::Matrix3Xd w_H_;
  std::vector<int> joint_, component_;  // (G) joint 1..31 and component 0..d-1 of group g
  std::array<Eigen::Matrix3d, kNumJoints> R_PJ_;
  std::array<Eigen::Matrix<double, 3, 6>, kNumJoints> omega_P_;
  std::array<bool, kNumJoints> decode_{}, moves_{};
  std::array<std::vector<int>, kNumJoints> ancestors_;
};

Eigen::Matrix3d Skew(const Eigen::Vector3d& r) {
  Eigen::Matrix3d S;
  S << 0.0, -r.z(), r.y(),  //
      r.z(), 0.0, -r.x(),   //
      -r.y(), r.x(), 0.0;
  return S;
}

}  // namespace

Eigen::MatrixXd CalcJointPositionJacobian(const FeatureNormalization& norm,
                                          const Eigen::Ref<const Eigen::VectorXd>& features) {
  FORESIGHT_THROW_UNLESS(features.size() == norm.num_features(),
                         "features has " + std::to_string(features.size()) +
                             " entries, the normalisation " + std::to_string(norm.num_features()));
  LinearizedKinematics lk(norm);
  lk.Calc(features);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3 * kNumJoints, norm.num_groups());
  for (int j = 1; j < kNumJoints; ++j) {
    for (const int i : lk.ancestors(j)) {
      const Eigen::Vector3d r = lk.p_HJ().col(j) - lk.p_HJ().col(i);
      for (int g = 0; g < norm.num_groups(); ++g) {
        if (lk.joint(g) == i) J.block<3, 1>(3 * j, g) = lk.w_H().col(g).cross(r);
      }
    }
  }
  return J;
}

Occupancy MotionPredictor::CalcOccupancyLinearized(
    const Forecast& forecast, const Eigen::Ref<const Eigen::VectorXd>& last_values) const {
  FORESIGHT_THROW_UNLESS(forecast.num_groups == num_groups(), "forecast of another model");
  const FeatureNormalization& norm = model_.norm;
  const int F = forecast.num_steps, G = forecast.num_groups;
  Occupancy occ;
  occ.mean_p_HJ.assign(F + 1, Eigen::Matrix3Xd::Zero(3, kNumJoints));
  occ.sigma_p_HJ.assign(F + 1, Eigen::Matrix3Xd::Zero(3, kNumJoints));
  occ.cov_p_HJ.assign(F + 1, std::vector<Eigen::Matrix3d>(kNumJoints, Eigen::Matrix3d::Zero()));
  occ.mean_p_HJ[0] = CalcJointPositionsFromArchiveFrame(H36mSkeleton(), last_values);
  // Step marginals only: the occupancy is per step, so psi's correlation across steps is unused.
  const Eigen::MatrixXd var = forecast.CalcMarginalVariance();
  LinearizedKinematics lk(norm);
  Eigen::VectorXd features = norm.feature_mean;
  std::array<Eigen::Matrix3d, kNumJoints> M;  // sum over joint i's groups of var w wᵀ
  for (int t = 0; t < F; ++t) {
    for (int g = 0; g < G; ++g) features(norm.active[g]) = forecast.mean(t, g);
    lk.Calc(features);
    occ.mean_p_HJ[t + 1] = lk.p_HJ();
    // J diag(var) Jᵀ per joint without forming J: the columns of joint i's groups are
    // w x r = -[r]x w with one r = p_HJ - p_HI for all of them, so their sum is
    // [r]x M_i [r]xᵀ, M_i = sum var w wᵀ: 3 x 3 work per (joint, ancestor) instead of per group.
    for (auto& m : M) m.setZero();
    for (int g = 0; g < G; ++g) {
      const auto w = lk.w_H().col(g);
      M[lk.joint(g)].noalias() += var(t, g) * (w * w.transpose());
    }
    for (int j = 1; j < kNumJoints; ++j) {
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (const int i : lk.ancestors(j)) {
        const Eigen::Matrix3d S = Skew(lk.p_HJ().col(j) - lk.p_HJ().col(i));
        cov.noalias() += S * M[i] * S.transpose();
      }
      // Rounding leaves S M Sᵀ asymmetric in the last bit; consumers may take a Cholesky.
      cov = 0.5 * (cov + cov.transpose()).eval();
      occ.cov_p_HJ[t + 1][j] = cov;
      occ.sigma_p_HJ[t + 1].col(j) = cov.diagonal().cwiseSqrt();
    }
  }
  return occ;
}

void MotionPredictor::SampleJointPositions(const Forecast& forecast, const SamplingOptions& options,
                                           std::span<const int> joints,
                                           std::span<double> out) const {
  const int F = forecast.num_steps, N = options.num_samples;
  const int J = static_cast<int>(joints.size());
  for (const int j : joints) {
    FORESIGHT_THROW_UNLESS(j >= 0 && j < kNumJoints, "joint " + std::to_string(j));
  }
  FORESIGHT_THROW_UNLESS(out.size() == static_cast<std::size_t>(N) * F * J * 3,
                         "out has " + std::to_string(out.size()) + " values, expected N F J 3 = " +
                             std::to_string(static_cast<std::size_t>(N) * F * J * 3));
  ForEachSampledStep(forecast, options, [&](int t, const internal::BatchKinematics& fk) {
    for (int i = 0; i < J; ++i) {
      for (int c = 0; c < 3; ++c) {
        const double* p = fk.p(joints[i], c).data();
        double* o = out.data() + (static_cast<std::size_t>(t) * J + i) * 3 + c;
        const std::size_t stride = static_cast<std::size_t>(F) * J * 3;
        for (int n = 0; n < N; ++n) o[n * stride] = p[n];
      }
    }
  });
}

}  // namespace foresight
