// The trained predictor as one self-describing file (issue 3 "Model file").
//
// Layout (little-endian):
//   8 bytes   magic "FSGPMDL\n"
//   u32       format version (kModelFormatVersion)
//   u64       n_json, then n_json bytes of JSON: format version, GpConfig, number of groups,
//             representation, window (H, F), active features, normalisation statistics (exact
//             doubles), provenance (protocol, training subjects and files, validation set, seed,
//             epochs, command line)
//   u64       n_params, then n_params doubles: GpParameters::data() (all groups' flat blocks)
//   u32       CRC-32 (zlib) of every preceding byte
// Loading checks the magic, the version, every size against the configuration, and the
// checksum, and names what is wrong. Files are written atomically.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/gp.h"

namespace foresight {

/// Version 6: GpConfig::noise_rank (a body with low-rank noise, `--noise low_rank`). Version 5
/// files (the calibration's feature factors and sample tails per activity bin,
/// ModelCalibration::activity_feature_scale, activity_scale_mixture), version 4 (the
/// root's speed bins, RootModel::noise_bin_edges), version 3 (no speed bins), version 2 (no
/// scale mixture) and version 1 (body model only, no calibration) still load.
inline constexpr std::uint32_t kModelFormatVersion = 6;
inline constexpr std::uint32_t kOldestModelFormatVersion = 1;

/// Where a model came from: enough to reproduce it and to say in every report what it saw.
struct ModelProvenance {
  std::string protocol = "p1";                 ///< "p1" or "p2"
  std::vector<std::string> training_subjects;  ///< e.g. S1 S5 S6 S7 S8
  std::vector<std::string> training_files;     ///< "S1/walking_1", ... (canonical order)
  long num_training_windows = 0;
  std::string validation = "";  ///< "test-subjects every 100th frame", "train"...
  std::uint64_t seed = 0;
  int epochs = 0;
  int best_epoch = 0;
  double best_val_nll = 0.0;
  double train_seconds = 0.0;
  std::string command;  ///< the command line that trained it
};

/// The root model as it is stored in a model file beside the body model.
struct RootModel {
  GpParameters params{GpConfig{}, 0};  ///< 3 groups; input_size = 3 (H - 1), output_size = F
  int num_past_poses = 12;             ///< H: observed poses (the newest included), 25 Hz
  double pose_dt = 0.04;               ///< [s]
  Eigen::Vector3d input_scale = Eigen::Vector3d::Ones();   ///< per component [m, m, rad]
  Eigen::Vector3d output_scale = Eigen::Vector3d::Ones();  ///< per component [m, m, rad]
  /// (F x 3) variance model per step and component (units², per s² and per (rad/s)²).
  Eigen::MatrixXd noise_a, noise_speed, noise_yaw_rate;
  /// Speed bins of the variance model's intercept (version 4; empty in older files): with the
  /// ascending edges [m/s] (B - 1 values), a window whose speed s falls in bin b >= 1 adds
  /// noise_bin_a[b - 1] (F x 3, >= 0) to noise_a. The root's error is not monotone in the speed:
  /// a person starting or stopping (0.1-0.35 m/s) is less predictable than one walking steadily
  /// (0.5-1.1 m/s), which one quadratic in s cannot fit.
  std::vector<double> noise_bin_edges;
  std::vector<Eigen::MatrixXd> noise_bin_a;
  /// The variance model's intercept at speed s (F x 3): noise_a plus its speed bin's term.
  Eigen::MatrixXd NoiseIntercept(double speed) const;
  int velocity_window = 5;  ///< intervals over which s and w are measured
  /// False with *error naming the field.
  bool IsValid(std::string* error) const;
};

/// A two-scale Gaussian mixture on the sampled deviations from the forecast mean: at step k a
/// sample's deviation is multiplied by narrow[k] with probability weight[k], else by wide[k].
/// One uniform u per sample decides at every step (narrow where u < weight[k]) and for every
/// group, so a sample is a whole-body future that is either near the mean or far from it: the
/// GP's position errors are heavier-tailed than one Gaussian (kurtosis 13-60 over steps 5-50 on
/// P1), which one scale per step cannot fit at 50, 80 and 95 % at once. Empty: none.
struct ScaleMixture {
  std::vector<double> weight, narrow, wide;  ///< (F) each
  bool empty() const { return weight.empty(); }
  /// The multiplier of a sample with uniform draw u at step k.
  double Multiplier(int k, double u) const { return u < weight[k] ? narrow[k] : wide[k]; }
};

/// Per-step calibration of a model, fitted on held-out windows (issue 10): empty vectors mean 1.
struct ModelCalibration {
  /// (F) multiplies the standard deviation of every group's forecast at step k (mean unchanged);
  /// MotionPredictor applies it, so every metric and sample sees the calibrated model.
  std::vector<double> feature_scale;
  /// (F) multiplies the standard deviations of the joint positions at step k after the root is
  /// applied (the simulation's occupancy in W), so that 95 % of true joints fall inside the
  /// spheres of radius 2.80 sigma_max that the regions are built from.
  std::vector<double> position_scale;
  /// Activity-conditioned position factors (Mondrian split-conformal): a window whose observed
  /// body activity (CalcBodyActivity, calibration.h) falls in bin b, with bins split at the
  /// ascending activity_edges [m/s] (B - 1 values), has its sphere factors from
  /// activity_position_scale[b] (B x F) instead of position_scale. The GP's noise does not depend
  /// on its input, so one factor per step is too wide for a person standing still and too narrow
  /// for one waving; this is the part of that the held-out windows can measure.
  std::vector<double> activity_edges;
  std::vector<std::vector<double>> activity_position_scale;
  /// The same factors for a person whose root stays where it is (the simulation's frozen root,
  /// `root_motion: false`): fitted on the body occupancy alone in the root's frame, against
  /// the body's own motion, since that is all such a region has to cover. Pooled (F) and per
  /// activity bin (B x F, when there are bins); empty: the root-applied factors above serve.
  std::vector<double> frozen_position_scale;
  std::vector<std::vector<double>> frozen_activity_position_scale;
  /// Applied by the samplers on top of feature_scale (MotionPredictor::SampleFeatures and all
  /// that sample); the Gaussian consumers (CalcOccupancyLinearized, the forecast's marginal
  /// variance) see feature_scale only.
  ScaleMixture scale_mixture;
  /// Activity-conditioned feature factors and tails (B x F and B, with activity_edges; empty:
  /// the pooled feature_scale and scale_mixture serve every window). A person standing still
  /// and one waving differ most in how far the body goes, which one factor per step cannot
  /// tell apart; the position factors above are fitted on top of these.
  std::vector<std::vector<double>> activity_feature_scale;
  std::vector<ScaleMixture> activity_scale_mixture;
  std::string fitted_on;  ///< what the factors were fitted on, for reports
  bool empty() const { return feature_scale.empty() && position_scale.empty(); }
  /// The position factors (F values, or none) for a window of this activity [m/s]: its bin's
  /// when the calibration is conditioned on activity and the activity is finite, else
  /// position_scale.
  std::span<const double> PositionScale(double activity) const;
  /// The factors for a frozen root: its bin's (or pooled) frozen factors when there are some,
  /// else PositionScale(activity).
  std::span<const double> PositionScale(double activity, bool frozen_root) const;
  /// The feature factors (F values, or none) and the tails for a window of this activity: its
  /// bin's when there are activity_feature_scale (activity_scale_mixture) and the activity is
  /// finite, else feature_scale (scale_mixture).
  std::span<const double> FeatureScale(double activity) const;
  const ScaleMixture& Mixture(double activity) const;
  /// Whether any factors are per activity bin (and so activity_edges is needed).
  bool HasActivityBins() const {
    return !activity_position_scale.empty() || !activity_feature_scale.empty() ||
           !activity_scale_mixture.empty();
  }
  /// The bin of activity (0 .. B - 1), or -1 without bins or for a non-finite activity.
  int ActivityBin(double activity) const;
};

/// Everything a forecast needs: GP parameters, which features they model and how they are
/// normalised, the window shape, and provenance.
struct PredictorModel {
  GpParameters params{GpConfig{}, 0};
  FeatureNormalization norm;
  WindowOptions window;
  ModelProvenance provenance;
  std::optional<RootModel> root;  ///< the learned root forecaster (version 2), if trained
  ModelCalibration calibration;

  /// Sizes agree: params groups = norm groups, config H/F = window H/F, the root's F and the
  /// calibration's lengths = F. False with *error.
  bool IsValid(std::string* error) const;
};

/// Writes model to path atomically. @throws std::invalid_argument if !model.IsValid(),
/// InputError if the file cannot be written.
void SavePredictorModel(const PredictorModel& model, const std::filesystem::path& path);

/// Reads a model file. @throws InputError naming the file and the problem: not a model file,
/// unsupported version, truncated, checksum mismatch, sizes that do not match the configuration,
/// bad JSON fields.
PredictorModel LoadPredictorModel(const std::filesystem::path& path);

}  // namespace foresight
