// The trained GP predictor in the simulation (issue 3): the observed keyframes of the replay ->
// the predictor's input window -> Forecast and Occupancy in the person's root frame H -> the
// constant-velocity root model into W (root_motion.h) -> the part regions of safety.md 3.2 that
// HumanOccupancy::predicted carries to the controller, plus the per-run prediction metrics of
// safety.md 7 (coverage, MPJPE and region size at 0.4 / 1.0 / 2.0 s, latency).
//
//   HumanPredictor predictor(MotionPredictor(LoadPredictorModel(path)), options);
//   PredictionUpdate u = predictor.Update(motion, start_frame, replay, keyframe, seed);
//   input.human.predicted = u.regions;   // u.regions[k - 1][part], W, k = 1..F
//
// Frames: Occupancy positions from the predictor are p_HJ (H = the root of the observed
// keyframe, archive axes, root rotation identity); the replay's X_WH of that keyframe maps them
// to W exactly (replay.h), so every output here is in W [m].
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "foresight/predictor/forecast.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/predictor/root_forecast.h"
#include "foresight/predictor/root_motion.h"
#include "foresight/sim/replay.h"
#include "foresight/sim/scenario.h"
#include "foresight/sim/sensing.h"
#include "foresight/sim/separation.h"

namespace foresight::sim {

/// The committed default model, FindShareDir("models")/p1_6d.fsgp: <source tree>/models/
/// p1_6d.fsgp, or the installed <prefix>/share/foresight/models/p1_6d.fsgp (share_dir.h).
std::filesystem::path DefaultModelPath();

/// Loads the predictor model of a scenario (ResolveModelPath) and checks it against the
/// scenario's predictor section. @throws InputError naming the scenario file if the model is
/// missing or unreadable, or if predictor.root_model is "learned" and it has no root forecaster
PredictorModel LoadScenarioModel(const PredictorOptions& options,
                                 const std::filesystem::path& scenario_file,
                                 std::filesystem::path* resolved = nullptr);

/// The distinct joints of HumanPartTable (17), in table order: the joints the regions are built
/// from and the prediction metrics count.
const std::vector<int>& PartJoints();

/// Where `model` (PredictorOptions::model) is: empty -> DefaultModelPath(); an absolute path as
/// it is; a relative path against the current directory, then against the parent of
/// FindShareDir("models") (the source tree, or <prefix>/share/foresight when installed), so
/// "models/p2_6d.fsgp" works from anywhere.
/// @throws InputError "<scenario_file>: predictor.model '<model>' not found (looked at ...)"
std::filesystem::path ResolveModelPath(const std::string& model,
                                       const std::filesystem::path& scenario_file);

/// The 99 x H input window of keyframe k (archive frame start_frame + 2 k): archive frames
/// start_frame + 2 (k - H + 1), ..., start_frame + 2 k, 25 Hz, oldest first. Frames before the
/// recording's first frame of the same parity repeat that frame (never a future frame).
/// @throws std::invalid_argument if num_input_frames < 1, k < 0 or the newest frame is past the
///   recording's end
Eigen::MatrixXd BuildInputWindow(const Motion& motion, int start_frame, int keyframe,
                                 int num_input_frames);

/// How predicted joint statistics become part regions (safety.md 3.2).
struct PredictedRegionOptions {
  double kappa = 2.80;              ///< sigma multiplier (95 % of a 3-D Gaussian), > 0
  double human_uncertainty = 0.02;  ///< [Z_d] added to every radius [m], >= 0
  HumanBodyOptions body;            ///< r_part, the body radii of safety.md 1.2
  /// c_k of safety.md 3.3 for k = 1..F: each >= 1; empty means 1 at every step, one value
  /// applies to every step. (Model files carry none yet; the scenario's predictor.calibration.)
  std::vector<double> calibration;
  /// c_k (1-based step), 1 where calibration has no entry.
  double CalibrationAt(int k) const;
  bool IsValid(std::string* error) const;
};

/// Part regions of each predicted step, in HumanPart order:
///   rho_jk = kappa c_k max_i sigma_jk,i + r_part(j) + Z_d,
///   region (part, k) = capsule mu_a,k -> mu_b,k (a = joint_from, b = joint_to of HumanPartTable)
///     with radius max(rho_a,k, rho_b,k) + max(|mu_a,k+1 - mu_a,k|, |mu_b,k+1 - mu_b,k|) / 2.
/// The displacement term covers the motion between step k and k + 1; the last step (k = F) uses
/// the displacement from F - 1 to F, as the motion goes on at about that speed.
/// @param[in] occupancy_W mean and sigma per joint (32) and step 0..F, in W [m]
/// @returns F vectors of kNumHumanParts capsules: [k - 1][part], k = 1..F
/// @throws std::invalid_argument if the options are invalid, F < 1 or sizes are not 3 x 32
std::vector<std::vector<Capsule>> CalcPredictedRegions(const Occupancy& occupancy_W,
                                                       const PredictedRegionOptions& options);

/// min over every step k and every (robot capsule, region) pair of the signed capsule distance
/// [m]; +infinity if either is empty. The robot stays at the given capsules: this is what a
/// predictive controller will compare with its stopping distance.
double CalcPredictedSeparation(std::span<const Capsule> robot,
                               const std::vector<std::vector<Capsule>>& regions);

/// The capsules of `capsules` not contained in another one of them: the union is the same. A
/// capsule is the convex hull of its two end balls, so it lies inside capsule B exactly when both
/// end balls do (dist(end, B's segment) + r <= r_B). Of equal capsules the first is kept. Used to
/// draw a horizon's regions with fewer translucent layers (the limbs' regions often lie inside the
/// torso's).
std::vector<Capsule> RemoveContainedCapsules(std::span<const Capsule> capsules);

/// A deterministic sampling seed per (scenario seed, update index) (splitmix64 of both).
std::uint64_t PredictionSeed(std::uint64_t scenario_seed, int update_index);

/// One prediction, all in W.
struct PredictionUpdate {
  int keyframe = 0;         ///< the newest observed replay keyframe k
  double t_observed = 0.0;  ///< its replay time k * 0.04 [s]
  Occupancy occupancy_W;    ///< (F + 1) steps, step 0 the observed pose, positions in W [m]
  std::vector<std::vector<Capsule>> regions;  ///< [k - 1][part], CalcPredictedRegions
  double latency_ms = 0.0;  ///< wall time of forecast + occupancy + root motion [ms]
};

/// The GP predictor of a run with its options. Update is const (MotionPredictor is).
class HumanPredictor {
 public:
  /// @throws std::invalid_argument if the options are invalid (samples < 1, kappa <= 0, ...)
  HumanPredictor(MotionPredictor predictor, const PredictorOptions& options,
                 const PredictedRegionOptions& regions = {});

  const MotionPredictor& predictor() const { return predictor_; }
  const PredictorOptions& options() const { return options_; }
  const PredictedRegionOptions& region_options() const { return regions_; }
  /// True if the root comes from the model's learned forecaster (options.root_model "learned",
  /// or "auto" with a model that has one).
  bool uses_learned_root() const { return root_.has_value(); }

  /// Predicts from keyframe k of `replay` (which replays `motion` from start_frame): input
  /// window BuildInputWindow, CalcForecast, CalcOccupancy with `seed`, then the root into W
  /// from the replay's X_WH of the last keyframes (options.root_motion; otherwise the root stays
  /// at keyframe k's pose without added uncertainty): the model's learned root forecast
  /// (ApplyRootForecast) or the constant-velocity model (ApplyRootMotion), as uses_learned_root();
  /// then the model's position calibration and CalcPredictedRegions. With `noise`, the root
  /// poses are the observed ones (ObservationNoise::Apply; the joint angles of the input window
  /// are the recording's: a tracker's angle noise is not modelled).
  PredictionUpdate Update(const Motion& motion, int start_frame, const HumanReplay& replay,
                          int keyframe, std::uint64_t seed,
                          const ObservationNoise* noise = nullptr) const;

 private:
  MotionPredictor predictor_;
  std::optional<RootForecaster> root_;
  PredictorOptions options_;
  PredictedRegionOptions regions_;
};

/// Prediction quality at one horizon over a run (safety.md 7).
struct HorizonMetrics {
  double horizon = 0.0;  ///< [s]
  int step = 0;          ///< k = horizon / 0.04
  int num_updates = 0;   ///< updates whose horizon lies inside the run
  /// Fraction of the true future positions of the HumanPartTable joints (17) inside their joint
  /// sphere of radius kappa max_i sigma_i around the predicted mean. Body radii and Z_d are not
  /// included: this is the calibration of the predictor's own uncertainty. A joint without
  /// spread (sigma 0: a frozen root's hips and upper legs, fixed by the skeleton where the
  /// forecast puts them) is not counted, as in the model's calibration (calibration.h), unless
  /// no joint has any (the oracle's exact forecast, judged on every joint).
  double coverage = 0.0;
  double mpjpe = 0.0;               ///< mean |true - mean| over those joints [m]
  double region_radius_mean = 0.0;  ///< mean part-region radius at this step [m]
};

/// The "prediction" block of summary.json.
struct PredictionSummary {
  ForecasterKind forecaster = ForecasterKind::kNone;
  std::string model;      ///< the resolved model path
  std::string occupancy;  ///< "linearized" or "sampled" (samples, sampling)
  int samples = 0;
  SamplingMode sampling = SamplingMode::kCoherent;
  double update_period = 0.0;  ///< [s]
  double kappa = 0.0;
  bool root_motion = false;
  std::string root_model;  ///< "learned", "constant_velocity" or "frozen" (root_motion false)
  int num_updates = 0;
  double latency_ms_mean = 0.0, latency_ms_median = 0.0, latency_ms_max = 0.0;
  std::vector<HorizonMetrics> horizons;  ///< 0.4, 1.0, 2.0 s
  nlohmann::json ToJson() const;
};

/// The horizons reported: 0.4, 1.0 and 2.0 s.
std::span<const double> PredictionMetricHorizons();

/// Accumulates PredictionSummary over a run.
class PredictionMetrics {
 public:
  /// @param[in] duration the run's length [s]: an update counts at a horizon only if
  ///   t_observed + horizon <= duration
  PredictionMetrics(const PredictorOptions& options, std::string model_path, double duration);
  /// Adds one update, used by the controller from run time t [s]; the truth is the replay's
  /// keyframe k + step.
  void Add(const PredictionUpdate& update, const HumanReplay& replay, double t);
  /// Names the root model in the summary (HumanPredictor::uses_learned_root).
  void SetRootModel(std::string name) { summary_.root_model = std::move(name); }
  PredictionSummary Summary() const;
  /// predictions.csv: one row per update, `t,t_observed,latency_ms` then per horizon h (0.4, 1,
  /// 2 s) `coverage_h,mpjpe_h,radius_h`: this update's fraction of the 17 joints (those with
  /// spread) inside their kappa-sigma sphere at t_observed + h, the 17's mean distance to the
  /// truth [m], and the mean
  /// radius of its regions at that step [m]; empty where the truth lies past the run's end.
  /// The summary's horizon numbers are these rows' means (joint- and update-weighted).
  std::string FormatCsv() const;

 private:
  /// One update: the rows of predictions.csv, and what Summary() totals (NaN: not counted at
  /// that horizon).
  struct UpdateRecord {
    double t = 0.0, t_observed = 0.0, latency_ms = 0.0;
    /// per horizon: joints inside, joints with spread, sum of the errors [m], mean radius [m]
    std::vector<double> covered, counted, error_sum, radius;
  };

  PredictionSummary summary_;  ///< the options; the numbers come from records_
  std::vector<UpdateRecord> records_;
  double duration_ = 0.0;
  mutable HumanPose truth_;
};

}  // namespace foresight::sim
