// The evaluation protocols of evaluation.md sections 6 and 7 over a whole test set: P1
// (probabilistic and stochastic metrics on joint positions) and P2 (deterministic mean angle
// error), for the GP and for the baselines, all plugged in through one Forecaster interface.
//
//   const PredictorModel model = LoadPredictorModel(path);
//   const MotionSet test = LoadMotions(root, TestSubjects(Protocol::kP1));
//   const TestWindowSelection selection = SelectP1TestWindows(test);         // 2137 windows
//   const auto methods = MakeP1Forecasters(model);  // GP coherent, GP independent, baselines
//   const P1Result result = EvaluateP1(methods, test, selection, EvaluationOptions{});
//   WriteFileAtomically(dir / "metrics.json", P1ResultToJson(result, info));
//
// Forecasters return sampled futures as feature trajectories of their representation (D x F,
// one column per future frame, 25 Hz). Positions are p_HJ of the 16 kept joints in the root
// frame H [m] (root rotation identity, fixed bone lengths, evaluation.md 7.1 item 8); rotations
// are the local R_PJ of the 32 joints.
//
// Determinism: window w's samples come from seeds derived only from (options.seed, w, method), and
// every accumulator sums in window order, so results are identical for any thread count.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/forecast.h"
#include "foresight/predictor/metrics.h"
#include "foresight/predictor/model_file.h"

namespace foresight {

// ---------------------------------------------------------------------------------------------
// Forecasters

/// Anything that turns the observed frames of a window into sampled futures.
class Forecaster {
 public:
  virtual ~Forecaster() = default;
  /// Short name used as a key in metrics.json, e.g. "gp_coherent", "zero_velocity".
  virtual std::string name() const = 0;
  /// One line for reports.
  virtual std::string description() const = 0;
  /// The representation of the returned feature trajectories.
  virtual Representation representation() const = 0;
  /// True if every sample is the same (a point forecast): the evaluation draws one.
  virtual bool deterministic() const = 0;
  /// Draws num_samples futures of F = num_output_frames frames from past_values (99 x H archive
  /// frames, 25 Hz, oldest first; H >= 2): (num_samples) x (D x F) features, D =
  /// NumFeatures(representation()). The same (past_values, num_samples, seed) gives the same
  /// samples. Thread-safe.
  virtual std::vector<Eigen::MatrixXd> SampleFutures(const Eigen::Ref<const Eigen::MatrixXd>& past,
                                                     int num_output_frames, int num_samples,
                                                     std::uint64_t seed) const = 0;
  /// Positions of the 16 kept joints of num_samples futures (FeaturesToPositions layout). The
  /// default draws SampleFutures in blocks of `batch` samples (block b seeded from seed and b)
  /// and runs FK on each; a forecaster with a faster path to positions overrides it. Thread-safe.
  virtual PositionSamples SampleKeptPositions(const Eigen::Ref<const Eigen::MatrixXd>& past,
                                              int num_output_frames, int num_samples,
                                              std::uint64_t seed, int batch) const;
};

/// The trained GP (MotionPredictor::CalcForecast then SampleFeatures in the given mode).
/// num_output_frames must equal the model's F; past must hold at least the model's H frames
/// (the last H are used).
class GpForecaster final : public Forecaster {
 public:
  GpForecaster(std::shared_ptr<const MotionPredictor> predictor, SamplingMode mode);
  std::string name() const override;
  std::string description() const override;
  Representation representation() const override;
  bool deterministic() const override { return false; }
  std::vector<Eigen::MatrixXd> SampleFutures(const Eigen::Ref<const Eigen::MatrixXd>& past,
                                             int num_output_frames, int num_samples,
                                             std::uint64_t seed) const override;
  /// All samples at once through MotionPredictor::SampleJointPositions (batch is not needed:
  /// no feature matrices are held). The draws are SampleFutures(past, F, N, seed)'s.
  PositionSamples SampleKeptPositions(const Eigen::Ref<const Eigen::MatrixXd>& past,
                                      int num_output_frames, int num_samples, std::uint64_t seed,
                                      int batch) const override;

 private:
  std::shared_ptr<const MotionPredictor> predictor_;
  SamplingMode mode_;
};

/// The GP's predictive mean as a point forecast (features of the mean, decoded per joint).
class GpMeanForecaster final : public Forecaster {
 public:
  explicit GpMeanForecaster(std::shared_ptr<const MotionPredictor> predictor);
  std::string name() const override { return "gp_mean"; }
  std::string description() const override;
  Representation representation() const override;
  bool deterministic() const override { return true; }
  std::vector<Eigen::MatrixXd> SampleFutures(const Eigen::Ref<const Eigen::MatrixXd>& past,
                                             int num_output_frames, int num_samples,
                                             std::uint64_t seed) const override;

 private:
  std::shared_ptr<const MotionPredictor> predictor_;
};

/// Zero velocity: every future frame repeats the last observed frame (exactly its features).
class ZeroVelocityForecaster final : public Forecaster {
 public:
  explicit ZeroVelocityForecaster(Representation rep) : rep_(rep) {}
  std::string name() const override { return "zero_velocity"; }
  std::string description() const override;
  Representation representation() const override { return rep_; }
  bool deterministic() const override { return true; }
  std::vector<Eigen::MatrixXd> SampleFutures(const Eigen::Ref<const Eigen::MatrixXd>& past,
                                             int num_output_frames, int num_samples,
                                             std::uint64_t seed) const override;

 private:
  Representation rep_;
};

/// Constant velocity in the representation's feature space: f(k) = f_H + k (f_H - f_{H-1}) for
/// future step k = 1..F (f_H the last observed frame's features); the features are then decoded
/// like any sample (6D by Gram-Schmidt, quaternions normalised, exp-maps as they are).
class ConstantVelocityForecaster final : public Forecaster {
 public:
  explicit ConstantVelocityForecaster(Representation rep) : rep_(rep) {}
  std::string name() const override { return "constant_velocity"; }
  std::string description() const override;
  Representation representation() const override { return rep_; }
  bool deterministic() const override { return true; }
  std::vector<Eigen::MatrixXd> SampleFutures(const Eigen::Ref<const Eigen::MatrixXd>& past,
                                             int num_output_frames, int num_samples,
                                             std::uint64_t seed) const override;

 private:
  Representation rep_;
};

using ForecasterList = std::vector<std::shared_ptr<const Forecaster>>;

/// The methods of a P1 run: GP coherent, GP independent (the paper's sampler), zero velocity,
/// constant velocity (baselines in the model's representation).
ForecasterList MakeP1Forecasters(std::shared_ptr<const MotionPredictor> predictor);
/// The methods of a P2 run: the same four and gp_mean (the GP point prediction is the chordal mean
/// of its samples in either mode).
ForecasterList MakeP2Forecasters(std::shared_ptr<const MotionPredictor> predictor);

// ---------------------------------------------------------------------------------------------
// Options and results

/// Windows done and an estimate of the seconds left.
using ProgressCallback =
    std::function<void(int windows_done, int num_windows, double seconds_left)>;

struct EvaluationOptions {
  /// N per window for the sampling methods: KDE NLL and coverage use all, P2 uses all (its
  /// default is set by the caller to 50). Deterministic methods draw 1.
  int num_samples = 1000;
  int num_stochastic_samples = 50;  ///< the first K for CRPS and ADE/FDE/APD (P1)
  bool upsample = true;             ///< HT's x2 upsampling for ADE and APD (7.5)
  std::uint64_t seed = 0;           ///< base seed; window w, method m use DeriveWindowSeed
  int num_threads = 2;              ///< OpenMP threads over windows
  int max_windows = 0;              ///< > 0: evaluate only the first max_windows windows of P1
                                    ///< or, for P2, of each action (quick runs)
  /// Samples per batch when converting features to positions: bounds memory (a batch of B
  /// samples of D x F features), does not change the results.
  int sample_batch = 100;
  ProgressCallback progress;  ///< called after windows complete (from one thread at a time)
  /// False with *error naming the field and its value.
  bool IsValid(std::string* error) const;
};

/// The seed of window w of method m: splitmix64 of (base, w, m); independent of threads.
std::uint64_t DeriveWindowSeed(std::uint64_t base, int window, int method);

/// The selection in numbers, for every report.
struct SelectionInfo {
  int num_windows = 0;                       ///< evaluated (after max_windows)
  int num_windows_selected = 0;              ///< in the full selection
  std::vector<std::string> missing_files;    ///< "S11/sittingdown_2", ...
  std::vector<std::string> excluded_files;   ///< "S11/directions_2"
  std::vector<std::string> actions;          ///< evaluated actions
  std::vector<std::string> skipped_actions;  ///< "directions: S5/directions_1 missing"
  int num_input_frames = 0;
  int num_output_frames = 0;
  int stride = 0;  ///< P1 only
};

/// One method's results under a protocol; Summary is the protocol's metric summary.
template <typename Summary>
struct MethodResult {
  std::string name;
  std::string description;
  bool deterministic = false;
  int num_samples = 0;  ///< N drawn per window
  Summary summary;
};

/// Every method's results under a protocol, with the windows they were computed on.
template <typename Summary>
struct ProtocolResult {
  SelectionInfo selection;
  std::vector<MethodResult<Summary>> methods;
  double wall_seconds = 0.0;
};

using P1MethodResult = MethodResult<ProbabilisticMetricsSummary>;
using P1Result = ProtocolResult<ProbabilisticMetricsSummary>;
using P2MethodResult = MethodResult<MeanAngleErrorSummary>;
using P2Result = ProtocolResult<MeanAngleErrorSummary>;

/// P1 over the windows of selection (SelectP1TestWindows of test_set) for every method:
/// positions of the 16 kept joints through FK for the samples and the truth, then every metric
/// of CalcProbabilisticWindowMetrics, grouped by action. Deterministic methods: one sample; no KDE
/// NLL or coverage; CRPS and ADE/FDE with that sample (APD = 0).
/// @throws std::invalid_argument if options are invalid, a method cannot forecast the window
/// shape, or selection is empty.
P1Result EvaluateP1(const ForecasterList& methods, const MotionSet& test_set,
                    const TestWindowSelection& selection, const EvaluationOptions& options);

/// P2 over selection (SelectP2TestWindows): per window the chordal mean per joint and frame of
/// options.num_samples sampled futures (one for a deterministic method), the wrapped ZYX Euler
/// error, per-action curves and their mean (7.4).
P2Result EvaluateP2(const ForecasterList& methods, const MotionSet& test_set,
                    const TestWindowSelection& selection, const EvaluationOptions& options);

/// Per-window P2 error curve (F) of one point prediction: R_PJ of every future frame (F x 32,
/// frame t's joint j at t*32 + j) against the truth archive values (99 x F).
Eigen::VectorXd CalcP2WindowError(const Eigen::Ref<const Eigen::MatrixXd>& truth_values,
                                  std::span<const Eigen::Matrix3d> R_PJ_predicted);

/// Ground-truth positions of the kept joints (F x 16 x 3) of archive values (99 x F).
PositionTrajectory TruePositions(const Eigen::Ref<const Eigen::MatrixXd>& truth_values);

/// Positions of the kept joints (N x F x 16 x 3) of feature samples ((N) x (D x F)).
PositionSamples FeaturesToPositions(Representation rep,
                                    const std::vector<Eigen::MatrixXd>& samples);

// ---------------------------------------------------------------------------------------------
// Efficiency

struct EfficiencyNumbers {
  long num_parameters = 0;           ///< stored doubles (GpParameters::data())
  long num_parameters_gpytorch = 0;  ///< as GPyTorch counts them (the paper's 0.24-0.35 M)
  double forecast_latency_ms = 0.0;  ///< median of the CalcForecast calls
  int forecast_repeats = 0;
  double positions_latency_50_ms = 0.0;    ///< sample 50 futures + FK, median
  double positions_latency_1000_ms = 0.0;  ///< sample 1000 futures + FK, median
  int positions_repeats = 0;
};

/// Parameter count and latencies of predictor on one window past (99 x H), single-threaded.
EfficiencyNumbers MeasureEfficiency(const MotionPredictor& predictor,
                                    const Eigen::Ref<const Eigen::MatrixXd>& past,
                                    int forecast_repeats = 1000, int positions_repeats = 20);

// ---------------------------------------------------------------------------------------------
// Reports

/// Everything about the run that is not a metric: printed into metrics.json and report.md.
struct EvaluationRunInfo {
  std::string protocol;  ///< "p1" or "p2"
  std::string model_path;
  std::string data_root;
  std::string command;
  ModelProvenance provenance;
  std::string representation;
  EvaluationOptions options;
  bool has_efficiency = false;
  EfficiencyNumbers efficiency;
};

/// metrics.json of a P1 run: "configuration", "selection", "efficiency", "methods": {name: {
/// "overall": {...curves and scalars...}, "per_action": {action: {...}}}}, "published".
std::string P1ResultToJson(const P1Result& result, const EvaluationRunInfo& info);
std::string P2ResultToJson(const P2Result& result, const EvaluationRunInfo& info);
/// report.md: paper-style tables with the published rows beside ours, and a short reading.
std::string P1ResultToMarkdown(const P1Result& result, const EvaluationRunInfo& info);
std::string P2ResultToMarkdown(const P2Result& result, const EvaluationRunInfo& info);

}  // namespace foresight
