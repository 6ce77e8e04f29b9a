// The evaluation protocols of evaluation.md sections 6 and 7 over a whole test set: P1
// (probabilistic and stochastic metrics on joint positions) and P2 (deterministic mean angle
// error), for the GP and for the baselines, all plugged in through one Forecaster interface;
// and p1g (issue 10): P1's windows in the frame of the last observed root pose with the root
// motion kept, for root models over the GP's body occupancy (section "P1g" below).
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
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/forecast.h"
#include "foresight/predictor/metrics.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/root_forecast.h"
#include "foresight/predictor/root_motion.h"
#include "foresight/predictor/root_trajectory.h"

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
  /// default is set by the caller to 50), p1g's body occupancy uses all (the caller's default
  /// is the simulation's 200). Deterministic methods draw 1.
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
// P1g: P1's windows with the root motion kept (issue 10)
//
// Frame L is the heading frame of a window's last observed root pose: the pose X_AH of
// root_trajectory.h (heading and horizontal position of the integrated root, tilt dropped) at
// the last observed 25 Hz frame, with archive axes: +y up, +z the person's heading, +x = up x
// forward (lateral), origin at the root's horizontal position. The truth of future step k is the
// body FK p_HJ of the archive frame (root rotation identity, as P1) placed by the integrated root
// pose of that frame: p_LJ = X_AL⁻¹ X_AH,k p_HJ. The 25 Hz frame s is the file's 50 Hz frame 2 s.
// Methods produce an Occupancy in L (mean and covariance per joint and step); the metrics use
// its mean and marginal sigma only, so they are the same for a sampled or a linearised
// occupancy.
//
//   const MotionSet test_50hz = LoadMotions(root, TestSubjects(Protocol::kP1),
//                                           LoadOptions{.downsample_to_25hz = false});
//   const TestWindowSelection selection = SelectP1TestWindows(DownsampleMotionSet(test_50hz));
//   const auto predictor = std::make_shared<const MotionPredictor>(model);
//   const GlobalMethodList methods = MakeP1gMethods(model, &notes);
//   const P1gResult result = EvaluateP1g(methods, predictor, test_50hz, selection, options);

/// The 25 Hz copy of a 50 Hz MotionSet (DownsampleTo25Hz of every motion; sequence indices,
/// missing and excluded lists unchanged), for window selections over the same sequences.
/// @throws std::invalid_argument if a motion is not at 50 Hz
MotionSet DownsampleMotionSet(const MotionSet& motions_50hz);

/// One window in frame L (see above), built from a 50 Hz recording.
struct GlobalWindow {
  Eigen::MatrixXd past_values;               ///< (99 x H) observed 25 Hz archive frames
  std::vector<Eigen::Isometry3d> past_X_LH;  ///< (H) root pose of each observed frame in L
                                             ///< (oldest first, back() = identity)
  std::vector<Eigen::Matrix3Xd> true_p_LJ;   ///< (F) (3 x 32) true positions, steps 1..F [m]
  Eigen::Matrix3Xd true_root_path;           ///< (3 x F) CalcRelativeRootPath of the future
                                             ///< poses: forward, lateral [m], yaw [rad]
};

/// The window of motion_50hz whose first observed 25 Hz frame is start: inputs 25 Hz frames
/// start .. start+H-1, targets start+H .. start+H+F-1 (50 Hz frames twice those).
/// @param[in] root IntegrateRootTrajectory(motion_50hz.values, 0, last) of the whole recording
/// @throws std::invalid_argument if the window does not fit, root is shorter than the motion, or
///   the motion is not at 50 Hz
GlobalWindow MakeGlobalWindow(const Motion& motion_50hz, const RootTrajectory& root, int start,
                              int num_input_frames, int num_output_frames);

/// How a p1g method moves the root over the horizon.
enum class GlobalRootMethod {
  kStill,             ///< the root stays at the last observed pose
  kConstantVelocity,  ///< ApplyRootMotion (root_motion.h)
  kLearned,           ///< RootForecaster + ApplyRootForecast (root_forecast.h)
};
/// "still", "constant_velocity", "learned".
std::string GlobalRootMethodToString(GlobalRootMethod method);

/// One p1g method: a body (the last observed pose, or the GP's occupancy in H) and a root model.
struct GlobalMethod {
  std::string name;         ///< key in metrics.json: "zero_velocity", "learned_root", ...
  std::string description;  ///< one line for reports
  bool gp_body = true;      ///< false: every step is the last observed pose, covariance 0
  GlobalRootMethod root = GlobalRootMethod::kStill;
  RootMotionOptions constant_velocity;                 ///< kConstantVelocity; up must be +y
  std::shared_ptr<const RootForecaster> learned_root;  ///< kLearned, non-null
  /// When set, step k's sigma (and sqrt of the covariance) is multiplied by the calibration's
  /// position factor for the window's observed activity (ModelCalibration::PositionScale of
  /// CalcBodyActivity) after the root is applied, as the simulation does.
  std::optional<ModelCalibration> position_calibration;
};
using GlobalMethodList = std::vector<GlobalMethod>;

/// The p1g methods of a model: zero_velocity (last pose, root still); constant_velocity (GP
/// body, ApplyRootMotion with the default RootMotionOptions but up = +y); learned_root (GP
/// body, the model's root forecaster) if the model has one, else a line in *notes saying it
/// was left out; and, if the model has position calibration factors, the default root method
/// again with them applied ("..._calibrated"). notes may be null.
/// @throws InputError if the model's root forecaster has another horizon than its body
GlobalMethodList MakeP1gMethods(const PredictorModel& model, std::vector<std::string>* notes);

/// The occupancy of the last observed frame (99 values) held for F steps: FK p_HJ at every
/// step, covariance 0.
Occupancy MakeStillOccupancy(const Eigen::Ref<const Eigen::VectorXd>& last_values,
                             int num_output_frames);

/// Method's occupancy in L for window, from the body occupancy in H (body_H: the GP's for a
/// gp_body method, ignored otherwise). @throws std::invalid_argument if a size disagrees or the
/// method is inconsistent (kLearned without a forecaster)
Occupancy CalcGlobalOccupancy(const GlobalMethod& method, const Occupancy& body_H,
                              const GlobalWindow& window);

/// p1g metrics of one window, per future step k = 1..F (index k - 1). Joints: the 16 kept ones
/// (KeptJoints()); the root is joint 0 of the occupancy (the FK's root sits at H's origin).
struct GlobalWindowMetrics {
  Eigen::VectorXd root_error;     ///< (F) horizontal |mean - true| of the root [m]
  Eigen::VectorXd root_covered;   ///< (F) 1 if the true root is inside its sphere, else 0
  Eigen::VectorXd root_radius;    ///< (F) the root sphere's radius kappa max_i sigma_i [m]
  Eigen::VectorXd mpjpe;          ///< (F) mean over joints of |mean - true| [m]
  Eigen::VectorXd crps;           ///< (F) Gaussian CRPS, mean over joints and x, y, z [m]
  Eigen::VectorXd coverage;       ///< (F) fraction of joints inside their sphere
  Eigen::VectorXd coverage_axis;  ///< (F) fraction of (joint, axis) with |error| <= 1.96 sigma
  Eigen::VectorXd radius;         ///< (F) mean over joints of kappa max_i sigma_i [m]
};

/// The metrics of one window. Spheres are the simulation's regions: centre the mean, radius
/// kappa max_i sigma_i (Occupancy::CalcRadius95), inside when |true - mean| <= radius. CRPS per
/// coordinate in L's axes is the closed form of N(mean, sigma²):
/// sigma (z (2 Phi(z) - 1) + 2 phi(z) - 1/sqrt(pi)), z = (y - mean) / sigma; |y - mean| when
/// sigma = 0 (a point forecast).
/// @param[in] occupancy_L steps 0..F in L; @param[in] true_p_LJ (F) (3 x 32) steps 1..F
/// @throws std::invalid_argument if the step or joint counts disagree
GlobalWindowMetrics CalcGlobalWindowMetrics(const Occupancy& occupancy_L,
                                            std::span<const Eigen::Matrix3Xd> true_p_LJ,
                                            double kappa = 2.80);

/// Means over windows of GlobalWindowMetrics (same field meanings) and the root's ADE.
struct GlobalMetricCurves {
  int num_windows = 0;
  GlobalWindowMetrics mean;  ///< each curve the mean over windows (root_covered: coverage)
  Eigen::VectorXd root_ade;  ///< (F) mean of root_error over steps 1..k
};

struct P1gSummary {
  GlobalMetricCurves all;                           ///< every window
  std::map<std::string, GlobalMetricCurves> group;  ///< per action
};

using P1gMethodResult = MethodResult<P1gSummary>;
using P1gResult = ProtocolResult<P1gSummary>;

/// The steps p1g reports: 10, 25, 50 (0.4, 1 and 2 s at 25 Hz).
inline constexpr std::array<int, 3> kP1gReportSteps = {10, 25, 50};

/// p1g over the windows of selection (SelectP1TestWindows of DownsampleMotionSet(test_50hz)):
/// per window, the GP body occupancy (CalcOccupancy, options.num_samples samples, coherent,
/// seed DeriveWindowSeed(options.seed, w, 0)) once, shared by every gp_body method, then each
/// method's CalcGlobalOccupancy and CalcGlobalWindowMetrics; means in window order, per action.
/// options: num_samples, seed, num_threads, max_windows (the first K windows) and progress are
/// used. predictor may be null if no method has a GP body.
/// @throws std::invalid_argument if options are invalid, there are no methods or windows, or
/// the predictor's window shape is not the selection's
P1gResult EvaluateP1g(const GlobalMethodList& methods,
                      std::shared_ptr<const MotionPredictor> predictor, const MotionSet& test_50hz,
                      const TestWindowSelection& selection, const EvaluationOptions& options);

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
  std::string protocol;  ///< "p1", "p1g" or "p2"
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
/// metrics.json of a p1g run: "configuration", "selection", "notes", "report_steps",
/// "methods": {name: {"overall": {"curves": {...}, "at": {"0.40s": {...}, ...}},
/// "per_action": {...}}}. notes: what was left out or assumed (MakeP1gMethods' notes).
std::string P1gResultToJson(const P1gResult& result, const EvaluationRunInfo& info,
                            const std::vector<std::string>& notes);
/// report.md of a p1g run: overall, walking, walkingdog and walkingtogether at 0.4 / 1 / 2 s,
/// and the 2 s numbers of every action.
std::string P1gResultToMarkdown(const P1gResult& result, const EvaluationRunInfo& info,
                                const std::vector<std::string>& notes);

}  // namespace foresight
