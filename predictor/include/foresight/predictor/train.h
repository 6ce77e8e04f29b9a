// Training the batched GP (gp-model.md 4-6, issue 3 "Training"): K-means initialisation of
// the inducing inputs, then per iteration one shuffled minibatch shared by all groups, a
// natural-gradient step on every q(u_l) (γ = 0.4) and one Adam step on all hyperparameters
// (lr 0.04, warm-up then cosine decay), early stopping on a validation callback.
//
// The training data is a plain struct so that any pipeline can fill it: per group (joint
// dimension) the normalised series of all training sequences concatenated, and the list of
// valid window starts (windows never cross a sequence boundary), shared by all groups.
//
//   GpTrainingData data;  data.series = ...;  data.window_starts = ...;
//   TrainOptions options;  GpParameters params(config, data.num_groups());
//   InitializeGpParameters(options, data, &params);
//   options.validation_nll = [&](const GpParameters& p) { return CalcMeanNll(p, val, val_windows);
//   }; TrainSummary summary = Train(options, data, &params);
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "foresight/predictor/gp.h"

namespace foresight {

/// Windows of H inputs and F outputs cut from per-group series. Window w of group g has inputs
/// series(g, s .. s+H−1) (oldest first) and outputs series(g, s+H .. s+H+F−1),
/// s = window_starts[w].
struct GpTrainingData {
  int input_size = 12;   ///< H
  int output_size = 50;  ///< F
  /// (G x T_total) normalised series of every group, row g contiguous (float storage; the maths
  /// runs in double).
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> series;
  std::vector<std::int64_t> window_starts;  ///< (N) first input index of each window

  int num_groups() const { return static_cast<int>(series.rows()); }
  std::int64_t num_windows() const { return static_cast<std::int64_t>(window_starts.size()); }
  /// False with *error naming the first window that leaves the series, or a size problem.
  bool IsValid(std::string* error) const;
};

/// Copies windows `windows` (indices into data.window_starts) of group g into X (H x n) and
/// Y (F x n), one column per window. @pre X, Y have at least windows.size() columns.
/// @throws std::invalid_argument if a window index is out of range
void GatherWindows(const GpTrainingData& data, int g, std::span<const std::int64_t> windows,
                   Eigen::Ref<Eigen::MatrixXd> X, Eigen::Ref<Eigen::MatrixXd> Y);

/// One line of progress, after every epoch.
struct EpochReport {
  int epoch = 0;                    ///< 1-based
  double elbo_per_datum = 0.0;      ///< mean over the epoch's iterations of Σ_g ℒ̂_g / N
  double val_nll = 0.0;             ///< validation NLL, NaN without a validation callback
  double adam_learning_rate = 0.0;  ///< at the epoch's last iteration
  double ngd_step_size = 0.0;
  double seconds = 0.0;             ///< wall time of the epoch (training + validation)
  int num_skipped_updates = 0;      ///< group updates skipped in this epoch (Cholesky failures)
  std::string BriefReport() const;  ///< "epoch 3  elbo/N -12.345  val nll 0.123  lr ..."
};

/// Options of Train and InitializeGpParameters; defaults from gp-model.md and issue 3.
struct TrainOptions {
  int minibatch_size = 2048;         ///< windows per iteration (the last one may be shorter)
  double ngd_step_size = 0.4;        ///< γ of the NG step on (m, C); < 2/L for stability
  double adam_learning_rate = 0.04;  ///< peak Adam learning rate on the hyperparameters
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.999;
  double adam_epsilon = 1e-8;        ///< on the gradient of GPyTorch's loss −ℒ̂/N
  int warmup_epochs = 3;             ///< linear warm-up of the Adam rate, then cosine decay
  int max_epochs = 50;               ///< the cosine decay spans all of them
  int patience = 10;                 ///< epochs without improvement before stopping
  double min_delta = 0.005;          ///< an improvement lowers the best val NLL by more than this
  std::uint64_t seed = 0;            ///< shuffling, W init, K-means (group g uses seed + g)
  int kmeans_sample_size = 4096;     ///< windows per group the K-means runs on
  int kmeans_max_iterations = 100;   ///< Lloyd iterations (stops early when stable)
  int max_consecutive_failures = 5;  ///< a group failing this often in a row stops training
  int num_threads = 0;               ///< OpenMP threads over groups; 0 = OpenMP's default
  /// Validation NLL (lower is better), called after every epoch; empty = no early stopping and
  /// the last parameters are kept.
  std::function<double(const GpParameters&)> validation_nll;
  std::function<void(const EpochReport&)> progress;  ///< called after every epoch, may be empty
  /// False with *error like "TrainOptions::minibatch_size = 0; must be > 0".
  bool IsValid(std::string* error) const;
};

enum class TrainStatus { kConverged, kIterationLimit, kFailed };
std::string TrainStatusToString(TrainStatus status);  ///< "converged", "iteration_limit", "failed"

/// What Train did; returned, never thrown.
struct TrainSummary {
  TrainStatus status = TrainStatus::kFailed;
  std::string message = "Train() was not called.";
  int epochs = 0;             ///< epochs run
  int best_epoch = 0;         ///< whose parameters were kept (1-based; 0 = none)
  double best_val_nll = 0.0;  ///< NaN without validation
  double final_elbo_per_datum = 0.0;
  std::int64_t iterations = 0;
  int num_cholesky_retries = 0;  ///< factorisations that needed jitter (all groups)
  int num_skipped_updates = 0;   ///< group updates skipped after a failure
  double seconds = 0.0;
  std::string BriefReport() const;  ///< one line for the CLI
};

/// Initial values (gp-model.md 6): Z by K-means on each group's inputs (seed + g; every latent
/// starts from the same centres), raw kernel and noise parameters 0, W ~ N(0, 1), c = 0, whitened
/// q: m ~ N(0, 1e-6 I), C = I; unwhitened q: the prior.
/// @pre params->num_groups() == data.num_groups(), sizes equal. @throws std::invalid_argument.
void InitializeGpParameters(const TrainOptions& options, const GpTrainingData& data,
                            GpParameters* params);

/// K-means++ seeding then Lloyd iterations on the columns of points (H x n); returns (H x k)
/// centres. An empty cluster is re-seeded with the point farthest from its centre; exactly
/// coincident centres are perturbed by ~1e-6.
Eigen::MatrixXd CalcKMeans(const Eigen::Ref<const Eigen::MatrixXd>& points, int k,
                           int max_iterations, std::uint64_t seed);

/// Trains params in place on data (see the header comment). Deterministic for options.seed and
/// independent of the thread count. On failure the parameters are the last good ones (never
/// NaN): the best epoch's with validation, else the current ones.
TrainSummary Train(const TrainOptions& options, const GpTrainingData& data, GpParameters* params);

/// Mean negative log predictive density per value: (1 / (G·n·F)) Σ_g Σ_w −log N(y_wg; E[y*],
/// Cov[y*]) over the windows `windows` of data, with the full F x F covariance (Woodbury).
double CalcMeanNll(const GpParameters& params, const GpTrainingData& data,
                   std::span<const std::int64_t> windows, int num_threads = 0);
/// The same over every window of data.
double CalcMeanNll(const GpParameters& params, const GpTrainingData& data, int num_threads = 0);

/// A factor-analysis fit C ≈ ΛΛᵀ + diag(ψ) of a covariance.
struct FactorAnalysis {
  Eigen::MatrixXd loadings;     ///< (F x r) Λ
  Eigen::VectorXd psi;          ///< (F) ψ >= min_psi
  double log_likelihood = 0.0;  ///< −½ (log|Σ| + tr(Σ⁻¹ C)) at the fit, per datum
  int iterations = 0;           ///< EM iterations run
};
/// Maximum-likelihood factor analysis of the covariance C (F x F, symmetric positive
/// semi-definite) with r factors: EM (Rubin and Thayer 1982) from the principal axes, until the
/// log-likelihood changes by at most tolerance (relative) or after max_iterations. EM is slow
/// where a variable is (nearly) a combination of the factors (a Heywood case, ψ at min_psi): on
/// the P1 body, 59 of 96 groups have a step at the floor and 85 run all 500 iterations, which
/// 2500 would improve by 0.0005 nats per value on the held-out windows.
/// @throws std::invalid_argument for a non-square or non-finite C or r outside [1, F]
FactorAnalysis FitFactorAnalysis(const Eigen::Ref<const Eigen::MatrixXd>& C, int rank,
                                 double min_psi, int max_iterations = 500,
                                 double tolerance = 1e-10);

/// The low-rank noise model fitted to a trained body with diagonal noise (gp-model.md 10;
/// `train --noise low_rank`): the same body with Cov(ε) = diag(τ) + UUᵀ (rank r, no shared
/// σ_0²), where (τ, U) maximise the ELBO for the body's q(u), kernels and W held fixed. For fixed
/// q the ELBO's noise terms are −½ [N log|Σ| + tr(Σ⁻¹ S)], S = Σ_n (r_n r_nᵀ + Wᵀ diag(σ²_n) W) +
/// N ε_y I over every training window, so the maximiser over diagonal-plus-rank-r Σ is the
/// factor analysis of S / N. The per-step marginals stay those of the mean and the residuals
/// (the diagonal of S / N), while the steps of one future get the correlation the residuals
/// have: training the noise jointly with the body (`--noise low_rank_joint`) lets the correlated
/// noise explain away what the latents should predict, and its means are worse.
/// @throws std::invalid_argument for a body with low-rank noise already or mismatched data;
///         std::runtime_error naming the group if an evaluation fails
GpParameters FitLowRankNoise(const GpParameters& params, const GpTrainingData& data, int rank,
                             int num_threads = 0, int max_batch = 2048);

}  // namespace foresight
