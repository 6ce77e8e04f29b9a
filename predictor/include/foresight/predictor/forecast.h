// Forecasting with a trained predictor: the GP's distribution over the next F frames of every
// modelled joint dimension (Forecast), samples of whole-body futures, and the positions those
// imply through forward kinematics (Occupancy), which is what the safety controller consumes.
//
//   MotionPredictor predictor(LoadPredictorModel("models/p1_6d.fsgp"));
//   Forecast f = predictor.CalcForecast(past_values);     // past_values: 99 x H archive frames
//   Occupancy occ = predictor.CalcOccupancy(f, past_values.rightCols(1), {});  // positions [m]
//
// Frames: positions are p_HJ, joint origins in the human root frame H with the archive's axes
// (+y up), root rotation identity (the protocol's FK), in metres. The simulation places H in
// the world. Step k = 0 is the last observed frame; steps k = 1..F are 1/25 s apart.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <span>
#include <vector>

#include "foresight/predictor/gp.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/random.h"

namespace foresight {

namespace internal {
class BatchKinematics;  // forecast.cc
}  // namespace internal

/// The forecast of one window, per group g (active feature), in the representation's units
/// (de-normalised): y_g ~ N(mean.col(g), psi_g psi_gᵀ + diag(noise_var.col(g))).
struct Forecast {
  int num_groups = 0;
  int num_steps = 0;  ///< F
  /// K: psi's columns per group, the body GP's L latents and then its noise rank r (the
  /// low-rank noise U, which the coherent sampler draws like the latents).
  int num_factors = 0;
  Eigen::MatrixXd mean;       ///< (F x G) predictive mean
  Eigen::MatrixXd psi;        ///< (F x K G) group g's low-rank factor in columns [gK, gK + K)
  Eigen::MatrixXd noise_var;  ///< (F x G) the diagonal part (likelihood noise + jitter)
  /// The model's calibrated tails (ModelCalibration::scale_mixture): the samplers multiply
  /// each sample's deviation from the mean by it; the moments below are the Gaussian's.
  ScaleMixture mixture;

  /// (F x F) full covariance of group g. @throws std::invalid_argument if g is out of range.
  Eigen::MatrixXd CalcCovariance(int g) const;
  /// (F x G) the per-step marginal variances, the diagonals of every CalcCovariance(g):
  /// squared row norms of psi_g plus noise_var.
  Eigen::MatrixXd CalcMarginalVariance() const;
};

/// How futures are drawn from a Forecast.
enum class SamplingMode {
  kCoherent,     ///< from the full F x F covariance: y = mean + psi ξ + sqrt(D) ε (default)
  kIndependent,  ///< each step independently from its marginal (the paper's sampler)
};
std::string SamplingModeToString(SamplingMode mode);  ///< "coherent", "independent"
/// @throws InputError naming the accepted values.
SamplingMode StringToSamplingMode(std::string_view name);

struct SamplingOptions {
  int num_samples = 200;
  SamplingMode mode = SamplingMode::kCoherent;
  std::uint64_t seed = 0;
  bool IsValid(std::string* error) const;
};

/// An occupancy sigma at or below this has no spread [m]: the skeleton fixes that joint or
/// coordinate where the forecast puts it (the hips at the root of the root frame; with a frozen
/// root also the upper legs), so there is nothing for a region to cover or a factor to fit.
inline constexpr double kFixedSpread = 1e-9;

/// Per joint and step, where the person will be: the mean and covariance of the sampled
/// positions. (F + 1) steps, step 0 the observed pose (covariance 0).
struct Occupancy {
  double dt = 1.0 / 25.0;                              ///< step period [s]
  std::vector<Eigen::Matrix3Xd> mean_p_HJ;             ///< (F+1) x (3 x 32) mean positions [m]
  std::vector<Eigen::Matrix3Xd> sigma_p_HJ;            ///< (F+1) x (3 x 32) per-axis std. dev. [m]
  std::vector<std::vector<Eigen::Matrix3d>> cov_p_HJ;  ///< (F+1) x (32) covariances [m²]

  int num_steps() const { return static_cast<int>(mean_p_HJ.size()) - 1; }
  /// Radius of the 95 % sphere of joint j at step k: kappa · max_i sigma_i (kappa = 2.80 covers
  /// 95 % of a 3-D Gaussian, safety.md 3.2). Body-part radii are added by the caller.
  double CalcRadius95(int k, int j, double kappa = 2.80) const;
};

/// The Jacobian of the joint positions with respect to the active features at one feature vector
/// (D, representation units, e.g. a forecast mean with the pruned features at their constants):
/// (3·32 x G), entry (3 J + a, g) = d p_HJ(a) / d features(norm.active[g]) [m per feature unit].
/// Analytic: a feature of joint I turns R_PI by a rotation vector omega (in P), which moves every
/// descendant J of I by (R_HP omega) x (p_HJ - p_HI); the features of static joints (identity
/// in FK) and of joints without children have zero columns. For exp-maps the tangent is that of
/// the exact map (ExactExpmapToRotation), which the decoder's eps changes by O(1e-7 / |r|).
/// @throws std::invalid_argument if features.size() != norm.num_features().
Eigen::MatrixXd CalcJointPositionJacobian(const FeatureNormalization& norm,
                                          const Eigen::Ref<const Eigen::VectorXd>& features);

/// Multiplies sigma (and the covariance by the square) of steps k = 1..min(F, scale.size()) by
/// scale[k - 1]: a model's position calibration (ModelCalibration::position_scale).
void ScaleOccupancySpread(std::span<const double> scale, Occupancy* occupancy);

/// Sampled whole-body futures: (N) x (F) x (3 x 32) joint positions p_HJ [m].
struct PositionTrajectories {
  std::vector<std::vector<Eigen::Matrix3Xd>> p_HJ;  ///< [sample][step] (3 x 32), steps 1..F
  int num_samples() const { return static_cast<int>(p_HJ.size()); }
};

/// A loaded model ready to forecast. Copyable; all methods const and thread-safe.
class MotionPredictor {
 public:
  /// @throws std::invalid_argument if !model.IsValid(); std::runtime_error if a group's
  /// factorisation fails.
  explicit MotionPredictor(PredictorModel model);

  const PredictorModel& model() const { return model_; }
  int num_input_frames() const { return model_.window.num_input_frames; }
  int num_output_frames() const { return model_.window.num_output_frames; }
  int num_groups() const { return model_.norm.num_groups(); }

  /// Forecast from the last H archive frames (99 x H, 25 Hz, oldest first), with the
  /// calibration of their observed body activity's bin (CalcBodyActivity) when it has bins.
  /// @throws std::invalid_argument if past_values is not 99 x H.
  Forecast CalcForecast(const Eigen::Ref<const Eigen::MatrixXd>& past_values) const;
  /// Forecast from normalised group inputs (G x H), as the test windows hold them, with the
  /// calibration of the bin of `activity` [m/s] (NaN: the pooled factors).
  Forecast CalcForecastNormalized(const Eigen::Ref<const Eigen::MatrixXd>& input,
                                  double activity = std::numeric_limits<double>::quiet_NaN()) const;

  /// N draws of group g's F future values (representation units): (N x F), row n a draw.
  /// @throws std::invalid_argument if g is out of range or the options are invalid.
  static Eigen::MatrixXd SampleGroup(const Forecast& forecast, int g,
                                     const SamplingOptions& options);
  /// Draws feature trajectories: (N) x (D x F), pruned features refilled with their constants.
  /// One generator seeded with options.seed draws all N samples of group 0, then of group 1, and
  /// so on, so a seed fixes every sample (but the first n of N samples differ from N = n).
  std::vector<Eigen::MatrixXd> SampleFeatures(const Forecast& forecast,
                                              const SamplingOptions& options) const;
  /// Joint positions of sampled futures (through DecodeJointRotations and FK).
  PositionTrajectories SamplePositions(const Forecast& forecast,
                                       const SamplingOptions& options) const;
  /// Mean and covariance of sampled positions per joint and step; step 0 is the FK of
  /// last_values (99, the last observed archive frame). The samples are those of
  /// SamplePositions(forecast, options) without the forecast's scale mixture: a Gaussian summary
  /// is what the regions' sphere factors are fitted on (calibration.h), as for
  /// CalcOccupancyLinearized. The work is vectorised over samples.
  Occupancy CalcOccupancy(const Forecast& forecast,
                          const Eigen::Ref<const Eigen::VectorXd>& last_values,
                          const SamplingOptions& options) const;
  /// The occupancy of CalcOccupancy without samples, by linearising FK about the forecast mean:
  /// at step k the active features are independent Gaussians (groups are independent in the
  /// model) with mean forecast.mean(k-1, g) and variance |psi_g(k-1, :)|² + noise_var(k-1, g);
  /// the mean positions are the FK of the mean features (pruned ones at their constants) and
  /// the covariances J diag(var) Jᵀ with J = CalcJointPositionJacobian at them. Step 0 is the
  /// FK of last_values (99) with covariance 0. Deterministic, 0.27 ms against the 5.3 ms of
  /// 200 samples (bench/forecast_bench). A first-order expansion misses the inward pull of the
  /// sampled mean (this mean lies up to 0.35 sampled sigma away over steps 1-10, 0.74 at far
  /// steps, mostly further out) and the second-order spread along axes the first order does
  /// not move; its max-axis sigma is 0.93-1.10 of 4000 samples' over steps 1-10 and up to 1.39
  /// at far steps, on 200 P1 test windows (tests/predictor/forecast/
  /// occupancy_linearized_test.cc).
  /// @throws std::invalid_argument if the forecast has another number of groups or
  /// last_values.size() != 99.
  Occupancy CalcOccupancyLinearized(const Forecast& forecast,
                                    const Eigen::Ref<const Eigen::VectorXd>& last_values) const;
  /// Positions p_HJ [m] of the given joints for the draws of SampleFeatures(forecast, options),
  /// straight from the sampler through the vectorised FK of CalcOccupancy, without feature
  /// matrices: out[((n F + t) J + i) 3 + c] = coordinate c of joints[i] in sample n at step
  /// t + 1 (metrics.h PositionSamples' layout). 26 ms for 1000 samples against SamplePositions'
  /// 61 ms (bench/forecast_bench).
  /// @throws std::invalid_argument if a joint is out of range or out.size() != N F J 3
  void SampleJointPositions(const Forecast& forecast, const SamplingOptions& options,
                            std::span<const int> joints, std::span<double> out) const;

 private:
  // Draws every step of options.num_samples futures and hands the batched FK of each step
  // t = 0..F-1 to visit; the draws are SampleFeatures'.
  void ForEachSampledStep(
      const Forecast& forecast, const SamplingOptions& options,
      const std::function<void(int, const internal::BatchKinematics&)>& visit) const;

  PredictorModel model_;
  GpPredictor gp_;
};

}  // namespace foresight
