// The learned global (root) motion forecast (issue 10): where the person's root will be over the
// body forecast's horizon, as a distribution, in the heading frame of the newest observed root
// pose. The body forecast (forecast.h) lives in that frame too; ApplyRootForecast carries a body
// occupancy into the frame O of the observed poses (W in the simulation).
//
// Model. Three groups of the batched LMC GP (gp.h), one per root component c of the heading frame:
// forward and lateral displacement [m] and yaw change [rad] at steps 1..F. Each group maps the
// same input, the past H - 1 poses' path relative to the newest (CalcRelativeRootPath: forward,
// lateral and yaw, each divided by input_scale(c)), to its F normalised outputs (value /
// output_scale(c)). The GP's homoscedastic noise cannot tell a standing person from a walking
// one, so the predictive noise is replaced by a variance model fitted on held-out windows,
//   var_c,k = latent part (psi psiᵀ)_kk + a_c,k + e_c,k[bin(s)] + b_c,k s² + d_c,k w²,
// with s the observed horizontal speed [m/s] and w the yaw rate [rad/s] over the last 0.2 s,
// e the intercept of s's speed bin (RootModel::noise_bin_edges; 0 in the lowest), coefficients
// >= 0 (FitRootNoiseModel). MuJoCo-free.
//
//   RootForecaster root(model.root.value());
//   Forecast r = root.CalcForecast(past_X_OH, up);         // 3 groups, F steps
//   Occupancy occ_O = ApplyRootForecast(occ_H, r, past_X_OH.back(), up);
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/forecast.h"
#include "foresight/predictor/gp.h"
#include "foresight/predictor/train.h"

namespace foresight {

inline constexpr int kNumRootComponents = 3;  ///< forward, lateral, yaw
/// "forward", "lateral", "yaw".
const char* RootComponentName(int c);

/// The GP input (3 (H - 1)) and the covariates (s, w) of a window of H root poses.
struct RootInput {
  Eigen::VectorXd x;      ///< normalised path: forward 0..H-2, then lateral, then yaw
  double speed = 0.0;     ///< [m/s] horizontal, over the last velocity_window intervals
  double yaw_rate = 0.0;  ///< [rad/s] absolute, same interval
};
/// path: (3 x H) CalcRelativeRootPath of the window relative to its newest pose (column H - 1).
RootInput MakeRootInput(const RootModel& model, const Eigen::Ref<const Eigen::Matrix3Xd>& path);

/// A loaded root model ready to forecast. Copyable; const methods thread-safe.
class RootForecaster {
 public:
  /// @throws std::invalid_argument if !model.IsValid()
  explicit RootForecaster(RootModel model);
  const RootModel& model() const { return model_; }
  int num_past_poses() const { return model_.num_past_poses; }
  int num_steps() const { return model_.params.config().output_size; }

  /// Forecast of (forward, lateral, yaw) at steps 1..F in the heading frame of past_X_OH.back()
  /// (de-normalised; noise_var from the variance model). Fewer than H poses: the oldest is
  /// repeated (a person who has just appeared is taken to have been standing).
  /// @throws std::invalid_argument if past_X_OH is empty
  Forecast CalcForecast(std::span<const Eigen::Isometry3d> past_X_OH,
                        const Eigen::Vector3d& up) const;
  /// The same from a relative path (3 x H), as training windows hold it.
  Forecast CalcForecastFromPath(const Eigen::Ref<const Eigen::Matrix3Xd>& path) const;
  /// The GP's own forecast (homoscedastic noise), for fitting the variance model.
  Forecast CalcGpForecast(const RootInput& input) const;

 private:
  RootModel model_;
  GpPredictor gp_;
};

/// occupancy_H (positions in the frame H of X_OH, archive axes) carried into O along the root
/// forecast: step k's root is p_k = o + forward_k f + lateral_k l, R_k = Rot(yaw_k, up) R_OH;
/// mean_OJ,k = p_k + R_k mean_HJ,k; covariance R_k cov_HJ R_kᵀ + the displacement variances
/// along f and l + var(yaw_k) (up x R_k mean_HJ)(up x R_k mean_HJ)ᵀ (the yaw linearised; root and
/// body independent, as the model has them). Step 0 is only changed in frame.
/// @throws std::invalid_argument if sizes disagree (root.num_steps != occupancy steps - 1)
Occupancy ApplyRootForecast(const Occupancy& occupancy_H, const Forecast& root,
                            const Eigen::Isometry3d& X_OH, const Eigen::Vector3d& up);

// ---------------------------------------------------------------------------------------------
// Training

/// Windows of root paths: window w is a (3 x (H + F)) relative path (reference column H - 1);
/// ids name the window's sequence and 25 Hz start frame.
struct RootWindowSet {
  std::vector<Eigen::Matrix3Xd> paths;
  std::vector<int> sequence;  ///< index into the MotionSet's motions
  std::vector<int> start;     ///< 25 Hz start frame s of the window
  std::size_t size() const { return paths.size(); }
};

/// The largest heading change between two 25 Hz poses that is a turn [rad] (7.5 rad/s). The
/// heading of a root bent far from upright (sitting down, lying: 565 of the 127 640 training
/// windows, all in sitting and sittingdown) jumps by up to 2.9 rad in one frame; no person turns
/// that fast.
inline constexpr double kMaxRootYawStep = 0.3;

/// Removes the windows whose path turns by more than max_yaw_step between two consecutive poses
/// anywhere (heading glitches, kMaxRootYawStep); returns how many. A glitch is no motion to
/// forecast: one window in 200 of them gave the root's yaw a 0.09 rad latent spread at 0.12 s
/// for everyone, standing people included (0.006 at 0.08 s, 0.027 at 0.16 s).
std::size_t DropHeadingGlitches(RootWindowSet* windows, double max_yaw_step = kMaxRootYawStep);

/// Every window of H + F 25 Hz poses (stride apart) of each 50 Hz motion whose first index is in
/// [begin_fraction, end_fraction) of the sequence and which ends before end_limit_fraction of it
/// (windows of the held-out tail start at or after the cut; training windows end before it).
/// @pre motions at 50 Hz (LoadOptions::downsample_to_25hz = false)
RootWindowSet BuildRootWindows(const MotionSet& motions_50hz, int H, int F, int stride,
                               double start_from_fraction, double end_before_fraction);

/// Root windows in the trainer's form: one chunk of 3 (H - 1) inputs and F outputs per window
/// and group (GpTrainingData's series), normalised by the model's scales.
GpTrainingData ToRootTrainingData(const RootModel& model, const RootWindowSet& windows);

/// The default speed edges of the variance model's bins [m/s]: at rest, shifting, starting or
/// stopping, slow, walking, fast (the held-out root error per bin is not monotone in the speed).
inline constexpr std::array<double, 6> kRootNoiseSpeedEdges = {0.1, 0.2, 0.35, 0.5, 0.8, 1.1};

struct RootTrainOptions {
  TrainOptions train;  ///< the body's defaults; validation_nll and progress set inside
  int num_latents = 3;
  int num_inducing = 25;
  /// Speed bins of the variance model (FitRootNoiseModel); empty: one intercept.
  std::vector<double> noise_speed_edges{kRootNoiseSpeedEdges.begin(), kRootNoiseSpeedEdges.end()};
  bool quiet = true;
};

struct RootTrainResult {
  RootModel model;
  TrainSummary summary;
  long num_training_windows = 0;
  long num_validation_windows = 0;
};

/// Trains the root model on train windows (early stopping on val by the GP's NLL), then fits
/// the variance model on val (FitRootNoiseModel). Scales are the components' standard deviations
/// over the training windows. @throws InputError if there are no windows
RootTrainResult TrainRootModel(const RootTrainOptions& options, const RootWindowSet& train,
                               const RootWindowSet& val, int H, int F,
                               const std::function<void(const EpochReport&)>& progress = {});

/// Fits a, b, d >= 0 of the variance model per step and component by iteratively reweighted
/// least squares on the squared residuals of windows (Gaussian likelihood of the residuals);
/// writes them into forecaster's model copy and returns the model.
/// With speed_edges, the intercept has a term per speed bin (RootModel::noise_bin_edges); a bin
/// with fewer than min_windows_per_bin windows is merged into its neighbour.
/// @throws std::invalid_argument if fewer than 3 windows or the edges are not ascending
RootModel FitRootNoiseModel(const RootForecaster& forecaster, const RootWindowSet& windows,
                            std::span<const double> speed_edges = {}, int min_windows_per_bin = 30);

}  // namespace foresight
