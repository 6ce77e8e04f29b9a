// The evaluation metrics of evaluation.md section 7, in float64.
//
// P1 (probabilistic and stochastic; per window w, future frame t, kept joint j, coordinate c,
// positions in metres, in the root frame H):
//   KDE NLL   NLL_wtj = min(clip, -log p̂(y)), p̂ a 3-D Gaussian KDE of the N samples with
//             H = N^(-2/7) Σ̂ + 1e-14 I (Σ̂ unbiased); summed over the 16 kept joints (and over the
//             14 without the hips, positions 0 and 3), mean over all windows.           (7.1)
//   CRPS      (1/M) Σ_i |x_i - y| - (1/(2M²)) Σ_i Σ_k |x_i - x_k| per coordinate, on the first
//             M = 50 samples, sorted O(M log M) form; means over c, j, w.               (7.2)
//   coverage  1[Q_lo <= y <= Q_hi], central intervals of the N samples at 50/80/95 %, numpy's
//             linear (type 7) quantiles, inclusive bounds; fractions over c, j, w.      (7.3)
//   ADE/FDE   best of the first K = 50 samples, norm over the 48-vector of a frame, horizons of
//   APD       25 and 50 frames; ADE and APD optionally on HT's x2 upsampling.          (7.5)
// P2 (deterministic, radians): the chordal L2 mean of sampled rotations and the wrapped intrinsic
//   ZYX Euler error err_w(t) = sqrt(Σ_{j=1..31} |wrap(e_gt - e_pred)|²), per-action means over
//   windows, table = mean of the action curves.                                          (7.4)
//
// Usage (P1, one accumulator per thread, merged afterwards; the result does not depend on how
// windows were spread over threads, because sums run in window-index order):
//
//   ProbabilisticMetricsOptions options;                      // the spec's defaults
//   ProbabilisticMetricsAccumulator total(options);
//   #pragma omp parallel
//   {
//     ProbabilisticMetricsAccumulator mine(options);
//     #pragma omp for schedule(dynamic)
//     for (int w = 0; w < num_windows; ++w) {
//       PositionSamples x = ...;    // 1000 x 50 x 16 x 3, sample positions of the kept joints
//       PositionTrajectory y = ...; // 50 x 16 x 3, ground truth
//       mine.AddWindow(w, action[w], x, y);
//     }
//     #pragma omp critical
//     total.Merge(mine);
//   }
//   ProbabilisticMetricsSummary summary = total.Finalize();   // curves over t, per action too
//
// All functions are thread-safe (no shared state); none starts OpenMP threads except the
// ...Batch function, which parallelises over windows.
#pragma once

#include <Eigen/Core>
#include <array>
#include <map>
#include <span>
#include <string>
#include <vector>

namespace foresight {

// ------------------------------------------------------------------------------------------
// Position arrays
// ------------------------------------------------------------------------------------------

/// Joint positions of N sampled futures of one window: N samples x T frames x J joints x 3
/// coordinates (x, y, z), row-major: element (s, t, j, c) is data()[((s*T + t)*J + j)*3 + c].
/// Positions p_HJ of the joint origins in the root frame H [m]. For the metrics, J = 16: the
/// kept joints in KeptJoints() order (skeleton.h), so positions 0 and 3 are joints 1 and 6.
/// Sample s's first h frames are contiguous (h*J*3 values from sample(s)).
class PositionSamples {
 public:
  PositionSamples() = default;
  /// Zero-filled. @throws std::invalid_argument if a size is negative.
  PositionSamples(int num_samples, int num_frames, int num_joints);
  /// Takes values in the layout above. @throws std::invalid_argument if values.size() != N*T*J*3.
  PositionSamples(int num_samples, int num_frames, int num_joints, std::vector<double> values);

  int num_samples() const { return num_samples_; }
  int num_frames() const { return num_frames_; }
  int num_joints() const { return num_joints_; }
  double& operator()(int s, int t, int j, int c) { return data_[Index(s, t, j, c)]; }
  double operator()(int s, int t, int j, int c) const { return data_[Index(s, t, j, c)]; }
  /// The T*J*3 values of sample s.
  double* sample(int s) { return data_.data() + Index(s, 0, 0, 0); }
  const double* sample(int s) const { return data_.data() + Index(s, 0, 0, 0); }
  double* data() { return data_.data(); }
  const double* data() const { return data_.data(); }
  std::size_t size() const { return data_.size(); }

 private:
  std::size_t Index(int s, int t, int j, int c) const {
    return ((static_cast<std::size_t>(s) * num_frames_ + t) * num_joints_ + j) * 3 + c;
  }
  int num_samples_ = 0;
  int num_frames_ = 0;
  int num_joints_ = 0;
  std::vector<double> data_;
};

/// One trajectory (ground truth or a point prediction): T frames x J joints x 3 coordinates,
/// row-major, element (t, j, c) at data()[(t*J + j)*3 + c]; p_HJ [m], as PositionSamples.
class PositionTrajectory {
 public:
  PositionTrajectory() = default;
  /// Zero-filled. @throws std::invalid_argument if a size is negative.
  PositionTrajectory(int num_frames, int num_joints);
  /// @throws std::invalid_argument if values.size() != T*J*3.
  PositionTrajectory(int num_frames, int num_joints, std::vector<double> values);

  int num_frames() const { return num_frames_; }
  int num_joints() const { return num_joints_; }
  double& operator()(int t, int j, int c) { return data_[Index(t, j, c)]; }
  double operator()(int t, int j, int c) const { return data_[Index(t, j, c)]; }
  double* data() { return data_.data(); }
  const double* data() const { return data_.data(); }
  std::size_t size() const { return data_.size(); }

 private:
  std::size_t Index(int t, int j, int c) const {
    return (static_cast<std::size_t>(t) * num_joints_ + j) * 3 + c;
  }
  int num_frames_ = 0;
  int num_joints_ = 0;
  std::vector<double> data_;
};

/// PositionSamples of the given joints from per-sample, per-frame skeleton positions, e.g. the
/// p_HJ of forecast.h's PositionTrajectories: p_HJ[s][t] is (3 x 32) for sample s, frame t [m].
/// Position p of the result is joint joints[p]; the default is KeptJoints() (skeleton.h).
/// @throws std::invalid_argument if the samples have different frame counts, a frame has too
/// few columns for a joint id, or a joint id is negative.
PositionSamples MakePositionSamples(const std::vector<std::vector<Eigen::Matrix3Xd>>& p_HJ,
                                    std::span<const int> joints = {});
/// The same for one trajectory: p_HJ[t] is (3 x 32) [m]. Default joints: KeptJoints().
PositionTrajectory MakePositionTrajectory(const std::vector<Eigen::Matrix3Xd>& p_HJ,
                                          std::span<const int> joints = {});

/// Positions (in the 16 kept-joint positions) left out of the "14-joint" sums and means: 0 and 3,
/// i.e. joints 1 and 6, the hips, which sit at fixed points when the root rotation is identity
/// (evaluation.md 7.1 item 7).
inline constexpr std::array<int, 2> kHipPositions = {0, 3};
/// Number of kept joints the metrics expect (positions per frame).
inline constexpr int kNumKeptPositions = 16;
/// Joints of the full skeleton, the divisor of the zero-filled "paper-comparable" CRPS (7.2).
inline constexpr int kNumSkeletonJoints = 32;

// ------------------------------------------------------------------------------------------
// KDE NLL (evaluation.md 7.1)
// ------------------------------------------------------------------------------------------

struct KdeNllOptions {
  double jitter = 1e-14;  ///< added to the diagonal of H after the Scott scaling [m²]
  double clip = 20.0;     ///< NLL values above this are set to it (from above only)
  /// False with *error like "KdeNllOptions::jitter = 0; must be > 0" (error may be null).
  bool IsValid(std::string* error) const;
};

/// Unclipped -log p̂(y) of the 3-D Gaussian KDE of the columns of x (3 x N, N >= 2):
/// H = N^(-2/7) Σ̂ + jitter I with Σ̂ the unbiased sample covariance, evaluated as
/// logsumexp_s[-½ (y - x_s)ᵀH⁻¹(y - x_s)] - ½ log det(2πH) - log N through the Cholesky factor.
/// Units: x, y in m; the density is per m³, so the NLL is usually negative.
/// @throws std::invalid_argument if N < 2 or jitter <= 0.
double CalcKdeNll(const Eigen::Ref<const Eigen::Matrix3Xd>& x, const Eigen::Vector3d& y,
                  double jitter = 1e-14);

/// Unclipped NLL for every (t, j) of one window: (T x J). Uses all N samples.
/// @throws std::invalid_argument if the shapes disagree, N < 2 or jitter <= 0.
Eigen::MatrixXd CalcKdeNllPerJoint(const PositionSamples& samples, const PositionTrajectory& truth,
                                   double jitter = 1e-14);

// ------------------------------------------------------------------------------------------
// CRPS (evaluation.md 7.2)
// ------------------------------------------------------------------------------------------

/// Standard (not "fair") ensemble CRPS of the M = x.size() values x at y:
/// (1/M) Σ|x_i - y| - (1/M²) Σ_i (2i - M - 1) x_(i) on the sorted x (i = 1..M). Units of x.
/// @throws std::invalid_argument if x is empty.
double CalcCrpsEnsemble(std::span<const double> x, double y);

/// CRPS per (t, j, c) over samples 0..num_samples-1 (the first K): (T x 3J), column 3j + c [m].
/// num_samples = 0 means all N.
/// @throws std::invalid_argument if the shapes disagree or num_samples is not in [0, N] or N = 0.
Eigen::MatrixXd CalcCrpsPerCoordinate(const PositionSamples& samples,
                                      const PositionTrajectory& truth, int num_samples = 50);

// ------------------------------------------------------------------------------------------
// Quantiles and coverage (evaluation.md 7.3)
// ------------------------------------------------------------------------------------------

/// numpy's default (linear, Hyndman-Fan type 7) quantile of x at probability q in [0, 1]:
/// h = (n-1) q, Q = x_(⌊h⌋) + (h - ⌊h⌋)(x_(⌊h⌋+1) - x_(⌊h⌋)), evaluated from the upper point
/// when the fraction is >= 0.5, exactly as numpy does. x need not be sorted.
/// @throws std::invalid_argument if x is empty or q is outside [0, 1].
double CalcQuantile(std::span<const double> x, double q);

/// Quantiles of all N samples per (t, j, c) at probability q: (T x 3J), column 3j + c [m].
/// @throws std::invalid_argument if N = 0 or q is outside [0, 1].
Eigen::MatrixXd CalcSampleQuantiles(const PositionSamples& samples, double q);

/// Central-interval indicators at level in (0, 1): 1 where Q_{(1-level)/2} <= y <= Q_{(1+level)/2}
/// over all N samples, else 0: (T x 3J), column 3j + c. Exactly the comparison of the computed
/// quantiles (it counts samples below y and computes a quantile only when y falls between the
/// two order statistics that bracket it, which keeps it O(N)).
/// @throws std::invalid_argument if the shapes disagree, N = 0 or level is outside (0, 1).
Eigen::MatrixXi CalcCoverageIndicators(const PositionSamples& samples,
                                       const PositionTrajectory& truth, double level);

// ------------------------------------------------------------------------------------------
// Best-of-K ADE, FDE and APD (evaluation.md 7.5)
// ------------------------------------------------------------------------------------------

struct TrajectoryMetricsOptions {
  int num_samples = 50;  ///< K: samples 0..K-1 are used
  bool upsample = true;  ///< HT's x2 linear upsampling for ADE and APD (never for FDE)
  /// False with *error naming the field (error may be null).
  bool IsValid(std::string* error) const;
};

struct TrajectoryMetrics {
  double ade = 0.0;  ///< min_k mean_t ||x_k(t) - y(t)|| over the J*3 vector of a frame [m]
  double fde = 0.0;  ///< min_k ||x_k(h) - y(h)|| at the horizon's last frame [m]
  double apd = 0.0;  ///< mean over pairs k < l of ||vec x_k - vec x_l|| (0 if K = 1) [m]
};

/// The three metrics on the first horizon_frames frames of samples and truth (cut first, then
/// upsampled if options.upsample). @throws std::invalid_argument if the shapes disagree,
/// horizon_frames is not in [1, T], or N < options.num_samples.
TrajectoryMetrics CalcTrajectoryMetrics(const PositionSamples& samples,
                                        const PositionTrajectory& truth, int horizon_frames,
                                        const TrajectoryMetricsOptions& options = {});

/// HT's x2 upsampling (torch interpolate, linear, align_corners=True) of a trajectory x
/// (T x D, one frame per row): output row k (of 2T) is read at input position k(T-1)/(2T-1).
/// T = 1 repeats the frame. @throws std::invalid_argument if T = 0.
Eigen::MatrixXd UpsampleTrajectory(const Eigen::Ref<const Eigen::MatrixXd>& x);

// ------------------------------------------------------------------------------------------
// P1: one window, all metrics, and the accumulator
// ------------------------------------------------------------------------------------------

struct ProbabilisticMetricsOptions {
  KdeNllOptions kde;                                       ///< jitter and clip
  int crps_num_samples = 50;                               ///< M: CRPS on samples 0..M-1
  std::vector<double> coverage_levels = {0.5, 0.8, 0.95};  ///< central-interval levels
  TrajectoryMetricsOptions trajectory;                     ///< K and the default upsampling switch
  std::vector<int> horizons_frames = {25, 50};             ///< ADE/FDE/APD horizons (1 s, 2 s)
  /// Which parts to compute. A single-sample baseline (zero velocity) sets compute_kde_nll =
  /// false (a KDE needs N >= 2) and the sample counts to 1.
  bool compute_kde_nll = true;
  bool compute_crps = true;
  bool compute_coverage = true;
  bool compute_trajectory = true;
  /// False with *error naming the field, its value and the constraint (error may be null).
  bool IsValid(std::string* error) const;
};

/// The P1 metrics of one window (T = samples.num_frames(), L = coverage levels, Hz = horizons).
/// "16" means all J positions, "14" all but kHipPositions. Parts that were not computed are empty.
struct ProbabilisticWindowMetrics {
  Eigen::VectorXd kde_nll_sum16;  ///< (T) Σ_j min(NLL_tj, clip) over the 16 positions
  Eigen::VectorXd kde_nll_sum14;  ///< (T) the same without positions 0 and 3
  int num_kde_nll_clipped = 0;    ///< (t, j) pairs with NLL > clip
  Eigen::VectorXd crps16;         ///< (T) CRPS mean over c and the 16 positions [m]
  Eigen::VectorXd crps14;         ///< (T) mean over c and the 14 positions [m]
  Eigen::VectorXd crps32;         ///< (T) Σ over the 16 positions / (32*3): zero-filled [m]
  Eigen::MatrixXd coverage16;     ///< (T x L) fraction of (j, c) covered, 16 positions
  Eigen::MatrixXd coverage14;     ///< (T x L) the same over the 14 positions
  std::vector<TrajectoryMetrics> trajectory;            ///< (Hz) at 25 Hz, no upsampling
  std::vector<TrajectoryMetrics> trajectory_upsampled;  ///< (Hz) ADE, APD upsampled; FDE raw
  /// The trajectory metrics the options' upsample switch selects.
  const std::vector<TrajectoryMetrics>& SelectedTrajectory(bool upsample) const {
    return upsample ? trajectory_upsampled : trajectory;
  }
};

/// All P1 metrics of one window. samples: N x T x J x 3 (J = 16 kept joints); truth: T x J x 3.
/// @throws std::invalid_argument if options are invalid, the shapes disagree, J <= 3 (the hip
/// positions must exist), N is below a sample count in use, or a horizon exceeds T.
ProbabilisticWindowMetrics CalcProbabilisticWindowMetrics(
    const PositionSamples& samples, const PositionTrajectory& truth,
    const ProbabilisticMetricsOptions& options = {});

/// CalcProbabilisticWindowMetrics for a batch of windows, in parallel over windows (OpenMP);
/// result w belongs to input w, and equals the serial result bit for bit.
/// @throws std::invalid_argument if samples.size() != truths.size() or as above.
std::vector<ProbabilisticWindowMetrics> CalcProbabilisticWindowMetricsBatch(
    std::span<const PositionSamples> samples, std::span<const PositionTrajectory> truths,
    const ProbabilisticMetricsOptions& options = {});

/// Means over windows, per frame (same field meanings as ProbabilisticWindowMetrics).
struct ProbabilisticMetricsMeans {
  int num_windows = 0;
  /// Curves are plain means over windows; num_kde_nll_clipped is the total over windows.
  ProbabilisticWindowMetrics mean;
};

struct ProbabilisticMetricsSummary {
  ProbabilisticMetricsMeans all;                           ///< every window
  std::map<std::string, ProbabilisticMetricsMeans> group;  ///< per group (action), by name
};

/// Collects P1 window results and averages them. Windows may arrive in any order and from any
/// thread-local accumulator (Merge); Finalize sums in ascending window index, so the summary is
/// the same for any split over threads. Copyable and movable.
class ProbabilisticMetricsAccumulator {
 public:
  explicit ProbabilisticMetricsAccumulator(ProbabilisticMetricsOptions options = {});

  const ProbabilisticMetricsOptions& options() const { return options_; }
  int num_windows() const { return static_cast<int>(entries_.size()); }

  /// Computes the window's metrics (CalcProbabilisticWindowMetrics) and adds them.
  void AddWindow(int window_index, const std::string& group, const PositionSamples& samples,
                 const PositionTrajectory& truth);
  /// Adds precomputed metrics of window window_index (>= 0, unique over all merged
  /// accumulators) belonging to group (e.g. the action; may be empty).
  /// @throws std::invalid_argument if window_index < 0 or the parts/shapes differ from the
  /// windows added before.
  void Add(int window_index, const std::string& group, ProbabilisticWindowMetrics metrics);
  /// Copies other's windows into this one. @throws std::invalid_argument as Add.
  void Merge(const ProbabilisticMetricsAccumulator& other);
  /// Means over all windows and per group, summed in window-index order.
  /// @throws std::invalid_argument if two windows share an index or no window was added.
  ProbabilisticMetricsSummary Finalize() const;

 private:
  struct Entry {
    int window_index;
    std::string group;
    ProbabilisticWindowMetrics metrics;
  };
  ProbabilisticMetricsOptions options_;
  std::vector<Entry> entries_;
};

// ------------------------------------------------------------------------------------------
// P2: SO(3) mean and the mean angle error (evaluation.md 7.4)
// ------------------------------------------------------------------------------------------

/// Chordal L2 mean of rotations: the element-wise mean M projected onto SO(3) by SVD
/// M = U Σ Vᵀ, R̄ = U diag(1, 1, det(U Vᵀ)) Vᵀ (roma special_procrustes).
/// @throws std::invalid_argument if R is empty.
Eigen::Matrix3d CalcChordalMeanRotation(std::span<const Eigen::Matrix3d> R);

/// Chordal means over S samples for each of P = R.size()/S items (e.g. P = T*32 frame-joint
/// pairs): R holds S consecutive blocks of P rotations (R[s*P + p]); returns (P).
/// @throws std::invalid_argument if num_samples < 1 or R.size() is not a multiple of it.
std::vector<Eigen::Matrix3d> CalcChordalMeanRotations(std::span<const Eigen::Matrix3d> R,
                                                      int num_samples);

/// wrap(a) = ((a + π) mod 2π) - π with a floored modulo (Python/torch), in [-π, π) [rad].
double WrapAngle(double a);

struct MeanAngleErrorOptions {
  bool wrap = true;  ///< wrap the Euler differences (HT/MO); false is MA's original form
  /// Joints whose error is set to 0: the root (ignore_root) and the 11 static joints of
  /// StaticJoints() (skeleton.h), {0, 5, 10, 15, 20, 21, 22, 23, 28, 29, 30, 31}.
  std::vector<int> zeroed_joints = {0, 5, 10, 15, 20, 21, 22, 23, 28, 29, 30, 31};
  /// MA's original form also drops every Euler dimension whose ground-truth standard deviation
  /// over the window's frames (population std, NumPy's default) is not above this (MA: 1e-4);
  /// 0 keeps them all (HT/MO) [rad].
  double min_truth_std = 0.0;
  /// False with *error naming the field (error may be null).
  bool IsValid(std::string* error) const;
};

/// err(t) = sqrt(Σ_j Σ_k d²_tjk), d = wrap(e_gt - e_pred), e the intrinsic ZYX Euler angles of
/// the local joint rotations R_PJ, over the joints not in zeroed_joints (and, with
/// min_truth_std > 0, the dimensions whose truth varies over the T frames) [rad].
/// R_PJ_truth and R_PJ_predicted: T*J rotations each, frame t's joint j at t*J + j (J = 32).
/// @returns (T). @throws std::invalid_argument if the sizes differ or are not a multiple of T,
/// or a zeroed joint is out of range.
Eigen::VectorXd CalcEulerAngleErrors(std::span<const Eigen::Matrix3d> R_PJ_truth,
                                     std::span<const Eigen::Matrix3d> R_PJ_predicted,
                                     int num_frames, const MeanAngleErrorOptions& options = {});

/// The 1-based frames of the MAE table at 25 Hz: 80, 160, 320, 400, 560, 720, 880, 1000 ms.
inline constexpr std::array<int, 8> kMaeReportFrames = {2, 4, 8, 10, 14, 18, 22, 25};

struct MeanAngleErrorSummary {
  std::vector<std::string> actions;          ///< (A) action names, sorted
  std::vector<int> num_windows;              ///< (A) windows per action
  std::vector<Eigen::VectorXd> action_mean;  ///< (A) x (T) mean of err over the action's windows
  Eigen::VectorXd table_mean;                ///< (T) mean of the A action curves [rad]
  /// curve at kMaeReportFrames (8 values). @throws std::invalid_argument if curve has < 25 rows.
  static Eigen::VectorXd AtReportFrames(const Eigen::VectorXd& curve);
};

/// Collects per-window MAE curves by action; deterministic like ProbabilisticMetricsAccumulator.
class MeanAngleErrorAccumulator {
 public:
  /// err: (T) of CalcEulerAngleErrors. @throws std::invalid_argument if window_index < 0 or T
  /// differs from the windows added before.
  void Add(int window_index, const std::string& action, Eigen::VectorXd err);
  void Merge(const MeanAngleErrorAccumulator& other);
  int num_windows() const { return static_cast<int>(entries_.size()); }
  /// @throws std::invalid_argument if two windows share an index or none was added.
  MeanAngleErrorSummary Finalize() const;

 private:
  struct Entry {
    int window_index;
    std::string action;
    Eigen::VectorXd err;
  };
  std::vector<Entry> entries_;
};

}  // namespace foresight
