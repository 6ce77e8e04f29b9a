// Per-step calibration of a trained model on held-out windows (issue 10; safety.md 3.3's c_k,
// split-conformal style): the factors of ModelCalibration (model_file.h).
//
//  - feature_scale[k]: the 95 % quantile over held-out windows and groups of |y - mean| / sd at
//    step k, divided by 1.96, so that every group's central 95 % interval covers 95 %.
//  - position_scale[k] (>= 1 unless widen_only is false): with feature_scale applied and the root
//  carried along (the model's
//    learned root if it has one, else constant velocity), the 95 % quantile over windows and
//    joints of |p_true - mean| / sigma_max at step k, divided by kappa = 2.80, so that 95 % of
//    true joints fall inside the 2.80 sigma_max spheres the simulation's regions are built from.
//
//  - activity_position_scale[b][k]: the same as position_scale for the windows of activity bin
//    b only (Mondrian split-conformal by the observed body activity).
//
//   const CalibrationWindows w = BuildCalibrationWindows(motions_50hz, H, F, 0.9, 5);
//   model.calibration = FitModelCalibration(model, w, CalibrationOptions{});
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/model_file.h"

namespace foresight {

/// Held-out windows: archive values at 25 Hz (99 x (H + F), the 50 Hz file's even frames) and
/// the root pose X_AH of each of those frames (root_trajectory.h, archive frame, +y up).
struct CalibrationWindows {
  std::vector<Eigen::MatrixXd> values;
  std::vector<std::vector<Eigen::Isometry3d>> X_AH;
  std::size_t size() const { return values.size(); }
};

/// Windows of H + F 25 Hz frames starting at or after start_from_fraction of each 50 Hz motion,
/// stride 25 Hz frames apart (the tails that training held out).
CalibrationWindows BuildCalibrationWindows(const MotionSet& motions_50hz, int H, int F,
                                           double start_from_fraction, int stride);

struct CalibrationOptions {
  double coverage = 0.95;
  double kappa = 2.80;  ///< the simulation's sphere multiplier (safety.md 3.2)
  /// The occupancy as the simulation computes it: linearised (CalcOccupancyLinearized, the
  /// default) or from num_samples samples with seed + w for window w.
  bool linearized = true;
  int num_samples = 200;
  std::uint64_t seed = 0;
  std::vector<int> joints;            ///< joints whose coverage counts; empty = all 32
  double root_acceleration_sd = 0.5;  ///< the constant-velocity root's, for a model without root
  /// position_scale >= 1 (safety.md 3.3's c_k >= 1): the held-out tails of the training
  /// sequences are calmer than the test subjects' clips (on P1's test windows, factors fitted on
  /// them below 1 lower the 2 s sphere coverage from 0.935 to 0.912), so the regions the robot
  /// acts on are only ever widened by them.
  bool widen_only = true;
  /// Windows binned by observed body activity (CalcBodyActivity) at its quantiles into this
  /// many bins, each with its own position factors (ModelCalibration::activity_position_scale);
  /// 1 = no bins. The bins' factors may be below 1: a bin's windows are alike in how much the
  /// person moves, which is what made pooled factors below 1 unsafe.
  int activity_bins = 5;
  /// With bins: fit the feature factors and the samples' tails per bin as well
  /// (ModelCalibration::activity_feature_scale, activity_scale_mixture), the position factors
  /// on top of them; false: one feature factor and one mixture per step for every window.
  bool activity_features = true;
  /// Fit ModelCalibration::scale_mixture on the calibrated positions' coordinates (P1's 16 kept
  /// joints in each frame's root frame, less the hips' fixed ones) so that the samples' 50, 80
  /// and 95 % intervals cover their share per step (FitScaleMixture); false: Gaussian samples.
  bool scale_mixture = true;
  /// Fit ModelCalibration::frozen_position_scale (and per bin): the spheres of the body
  /// occupancy alone, for a simulated person whose root stays put.
  bool frozen_root = true;
};

/// One step of a ScaleMixture (model_file.h).
struct ScaleMixtureStep {
  double weight = 1.0, narrow = 1.0, wide = 1.0;
};

/// The mixture whose |Z| has the 0.5, 0.8 and 0.95 quantiles of abs_z (a step's |error| / sd
/// over held-out windows): the 0.95 quantile exactly, the 0.5 and 0.8 quantiles by least squares
/// in log over weights in [0, 1] and narrow / wide ratios in (0, 1] (a grid of 0.02 by 0.01,
/// refined tenfold around its best). Values from one Gaussian give narrow = wide.
/// @throws std::invalid_argument if abs_z has fewer than 20 values or a zero median
ScaleMixtureStep FitScaleMixture(std::vector<double> abs_z);

/// The observed body activity of a window of archive frames at 25 Hz (99 x n, n >= 2) [m/s]:
/// the RMS over consecutive frames and the 16 kept joints (KeptJoints()) of the joint speed in
/// the root's own frame (the root's motion left out: the root forecaster models that). About
/// 0.05 m/s for a person standing and phoning, 0.5 m/s and more for one walking or waving.
/// @throws std::invalid_argument if values is not 99 x n with n >= 2
double CalcBodyActivity(const Eigen::Ref<const Eigen::MatrixXd>& values);

/// "< 0.06 m/s", "0.06 - 0.21 m/s", ">= 0.21 m/s": bin b of calibration's activity bins.
std::string ActivityBinLabel(const ModelCalibration& calibration, int b);

/// The factors for model (its own calibration is ignored) from windows.
/// @throws std::invalid_argument if windows is empty or sizes disagree with the model
ModelCalibration FitModelCalibration(const PredictorModel& model, const CalibrationWindows& windows,
                                     const CalibrationOptions& options);

/// One fold of a cross-conformal calibration: windows of one person, forecast by a model that
/// has not seen them (trained without that person). Both are borrowed.
struct CalibrationFold {
  const PredictorModel* model = nullptr;
  const CalibrationWindows* windows = nullptr;
};

/// The factors from every fold's ratios pooled: each window is measured against its own fold's
/// model (its own calibration ignored), and one set of factors fits them all. The folds' models
/// must share the window sizes.
/// @throws std::invalid_argument if there is no fold, a fold has no windows or sizes disagree
ModelCalibration FitModelCalibration(std::span<const CalibrationFold> folds,
                                     const CalibrationOptions& options);

/// Per step k (F values each): the share of held-out feature values inside the model's central
/// `coverage` interval (mean +- 1.96 sd for 0.95), and of true joints inside the spheres of radius
/// kappa sigma_max, with the model's own calibration applied (as FitModelCalibration measures).
struct CalibrationCoverage {
  std::vector<double> feature, position;
  std::vector<double> position_frozen;  ///< the frozen root's spheres (body occupancy alone)
  /// Per activity bin of the model's calibration (B x F), when it has bins.
  std::vector<std::vector<double>> position_by_activity;
  /// Per counted joint (options.joints, else all 32, in that order; J x F): position and
  /// position_frozen of that joint alone. Every window counts each joint once, so a joint
  /// group's coverage is the mean of its joints'. NaN for a joint that the skeleton fixes in the
  /// frame measured (no spread: the frozen root's hips and upper legs), which no share counts.
  std::vector<std::vector<double>> position_by_joint, position_frozen_by_joint;
};
CalibrationCoverage CalcCalibrationCoverage(const PredictorModel& model,
                                            const CalibrationWindows& windows,
                                            const CalibrationOptions& options);

}  // namespace foresight
