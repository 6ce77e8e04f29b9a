// Implementation of foresight/predictor/train.h: initialisation, the NGD + Adam training loop
// with OpenMP over groups, and the validation NLL.
#include "foresight/predictor/train.h"

#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>

#include "foresight/predictor/error.h"
#include "gp/gp_internal.h"

namespace foresight {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

// The low-rank noise factor's initial amplitude in normalised units: sp(0) = 0.69 is the initial
// per-step noise, so the correlated part starts at a few percent of it.
constexpr double kInitialNoiseFactor = 0.2;

template <typename T>
bool Fail(std::string* error, const char* type, const char* field, T value,
          const char* constraint) {
  if (error != nullptr) {
    std::ostringstream os;
    os << type << "::" << field << " = " << value << "; " << constraint;
    *error = os.str();
  }
  return false;
}

int ThreadCount(int requested) { return requested > 0 ? requested : omp_get_max_threads(); }

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

bool GpTrainingData::IsValid(std::string* error) const {
  if (input_size <= 0)
    return Fail(error, "GpTrainingData", "input_size", input_size, "must be > 0");
  if (output_size <= 0) {
    return Fail(error, "GpTrainingData", "output_size", output_size, "must be > 0");
  }
  const std::int64_t span = input_size + output_size;
  for (std::size_t w = 0; w < window_starts.size(); ++w) {
    const std::int64_t s = window_starts[w];
    if (s < 0 || s + span > series.cols()) {
      std::ostringstream os;
      os << "GpTrainingData::window_starts[" << w << "] = " << s << "; window of " << span
         << " values leaves the series of length " << series.cols();
      if (error != nullptr) *error = os.str();
      return false;
    }
  }
  return true;
}

void GatherWindows(const GpTrainingData& data, int g, std::span<const std::int64_t> windows,
                   Eigen::Ref<MatrixXd> X, Eigen::Ref<MatrixXd> Y) {
  const int H = data.input_size, F = data.output_size;
  const float* row = data.series.data() + static_cast<std::int64_t>(g) * data.series.cols();
  const std::int64_t n = data.num_windows();
  for (std::size_t j = 0; j < windows.size(); ++j) {
    FORESIGHT_THROW_UNLESS(windows[j] >= 0 && windows[j] < n,
                           "window index " + std::to_string(windows[j]));
    const float* s = row + data.window_starts[windows[j]];
    for (int i = 0; i < H; ++i) X(i, j) = s[i];
    for (int t = 0; t < F; ++t) Y(t, j) = s[H + t];
  }
}

std::string EpochReport::BriefReport() const {
  char buf[256];
  std::snprintf(
      buf, sizeof(buf),
      "epoch %3d  elbo/N %12.4f  val nll %9.5f  adam lr %.5f  ngd %.2f  %6.2f s%s", epoch,
      elbo_per_datum, val_nll, adam_learning_rate, ngd_step_size, seconds,
      num_skipped_updates > 0 ? ("  skipped " + std::to_string(num_skipped_updates)).c_str() : "");
  return buf;
}

bool TrainOptions::IsValid(std::string* error) const {
  const char* T = "TrainOptions";
  if (minibatch_size <= 0) return Fail(error, T, "minibatch_size", minibatch_size, "must be > 0");
  if (!(ngd_step_size > 0 && ngd_step_size <= 1)) {
    return Fail(error, T, "ngd_step_size", ngd_step_size, "must be in (0, 1]");
  }
  if (!(adam_learning_rate >= 0)) {
    return Fail(error, T, "adam_learning_rate", adam_learning_rate, "must be >= 0");
  }
  if (!(adam_beta1 >= 0 && adam_beta1 < 1))
    return Fail(error, T, "adam_beta1", adam_beta1, "must be in [0, 1)");
  if (!(adam_beta2 >= 0 && adam_beta2 < 1))
    return Fail(error, T, "adam_beta2", adam_beta2, "must be in [0, 1)");
  if (!(adam_epsilon > 0)) return Fail(error, T, "adam_epsilon", adam_epsilon, "must be > 0");
  if (max_epochs <= 0) return Fail(error, T, "max_epochs", max_epochs, "must be > 0");
  if (warmup_epochs < 0 || warmup_epochs >= max_epochs) {
    return Fail(error, T, "warmup_epochs", warmup_epochs, "must be in [0, max_epochs)");
  }
  if (patience <= 0) return Fail(error, T, "patience", patience, "must be > 0");
  if (!(min_delta >= 0)) return Fail(error, T, "min_delta", min_delta, "must be >= 0");
  if (kmeans_sample_size <= 0) {
    return Fail(error, T, "kmeans_sample_size", kmeans_sample_size, "must be > 0");
  }
  if (kmeans_max_iterations <= 0) {
    return Fail(error, T, "kmeans_max_iterations", kmeans_max_iterations, "must be > 0");
  }
  if (max_consecutive_failures <= 0) {
    return Fail(error, T, "max_consecutive_failures", max_consecutive_failures, "must be > 0");
  }
  if (num_threads < 0) return Fail(error, T, "num_threads", num_threads, "must be >= 0");
  return true;
}

std::string TrainStatusToString(TrainStatus status) {
  switch (status) {
    case TrainStatus::kConverged:
      return "converged";
    case TrainStatus::kIterationLimit:
      return "iteration_limit";
    case TrainStatus::kFailed:
      return "failed";
  }
  return "unknown";
}

std::string TrainSummary::BriefReport() const {
  std::ostringstream os;
  os << TrainStatusToString(status) << ": " << epochs << " epochs (" << iterations
     << " iterations) in " << seconds << " s; best epoch " << best_epoch << ", val nll "
     << best_val_nll << "; elbo/N " << final_elbo_per_datum << "; " << num_cholesky_retries
     << " Cholesky retries, " << num_skipped_updates << " skipped updates";
  if (!message.empty()) os << "; " << message;
  return os.str();
}

void InitializeGpParameters(const TrainOptions& options, const GpTrainingData& data,
                            GpParameters* params) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  FORESIGHT_THROW_UNLESS(data.IsValid(&error), error);
  const GpConfig& config = params->config();
  FORESIGHT_THROW_UNLESS(params->num_groups() == data.num_groups(), "group counts differ");
  FORESIGHT_THROW_UNLESS(
      config.input_size == data.input_size && config.output_size == data.output_size,
      "window sizes of config and data differ");
  FORESIGHT_THROW_UNLESS(data.num_windows() > 0, "no training windows");
  const int H = config.input_size, F = config.output_size, L = config.num_latents,
            M = config.num_inducing;
  const std::int64_t N = data.num_windows();
  const int n = static_cast<int>(std::min<std::int64_t>(N, options.kmeans_sample_size));
  params->data().setZero();
#pragma omp parallel for schedule(dynamic, 1) num_threads(ThreadCount(options.num_threads))
  for (int g = 0; g < data.num_groups(); ++g) {
    std::mt19937_64 rng(options.seed + static_cast<std::uint64_t>(g));
    // A random subsample of windows (partial Fisher-Yates) for the K-means.
    std::vector<std::int64_t> idx(N);
    for (std::int64_t i = 0; i < N; ++i) idx[i] = i;
    for (int i = 0; i < n; ++i) {
      std::uniform_int_distribution<std::int64_t> pick(i, N - 1);
      std::swap(idx[i], idx[pick(rng)]);
    }
    MatrixXd X(H, n), Y(F, n);
    GatherWindows(data, g, std::span<const std::int64_t>(idx.data(), n), X, Y);
    const MatrixXd centres = CalcKMeans(X, M, options.kmeans_max_iterations, rng());
    GpBlockView v = params->view(g);
    for (int s = 0; s < config.num_inducing_sets(); ++s) v.Z(s) = centres;
    std::normal_distribution<double> n01;
    for (int t = 0; t < F; ++t) {
      for (int l = 0; l < L; ++l) v.W()(l, t) = n01(rng);
    }
    for (int l = 0; l < L; ++l) {
      if (config.whitened) {
        for (int i = 0; i < M; ++i) v.m()(i, l) = 1e-3 * n01(rng);
        v.C(l).setIdentity();
      } else {
        // The prior: m = c 1 = 0, C = chol(K_uu).
        const GpHyper hp = CalcGpHyper(config, v);
        const MatrixXd Z = v.Z(v.set_of(l));
        const MatrixXd zz = Z.transpose() * Z;
        MatrixXd r2(M, M), phi(M, M), chi(M, M);
        for (int a = 0; a < M; ++a) {
          for (int c = 0; c < M; ++c) r2(a, c) = (Z.col(a) - Z.col(c)).squaredNorm();
        }
        internal::EvalStationary(config.kernel, hp.scale(l), hp.lengthscale(l), r2, phi, chi);
        MatrixXd K = hp.scale(l) * phi + hp.linear(l) * zz;
        K.diagonal().array() += config.jitter_u;
        FORESIGHT_DEMAND(
            CholeskyWithRetries(K, config.cholesky_retry_jitter, config.cholesky_max_retries) >= 0);
        v.C(l) = K;
        v.m().col(l).setZero();
      }
    }
    // U = 0 is a saddle (its gradient 2 (∂ℒ/∂Σ) U vanishes), so the low-rank noise starts from
    // smooth cosines over the steps: a constant (what the shared σ_0² would be), then one and
    // more half-waves. Deterministic, and the draws above stay those of the diagonal model.
    auto U = v.U();
    for (int j = 0; j < U.cols(); ++j) {
      for (int t = 0; t < F; ++t) {
        U(t, j) = kInitialNoiseFactor * std::cos(std::numbers::pi * j * (t + 0.5) / F);
      }
    }
  }
}

TrainSummary Train(const TrainOptions& options, const GpTrainingData& data, GpParameters* params) {
  TrainSummary summary;
  summary.message.clear();
  const auto start = std::chrono::steady_clock::now();
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  FORESIGHT_THROW_UNLESS(data.IsValid(&error), error);
  FORESIGHT_THROW_UNLESS(params->num_groups() == data.num_groups(), "group counts differ");
  const GpConfig& config = params->config();
  const GpLayout& layout = params->layout();
  FORESIGHT_THROW_UNLESS(
      config.input_size == data.input_size && config.output_size == data.output_size,
      "window sizes of config and data differ");
  FORESIGHT_THROW_UNLESS(data.num_windows() > 0, "no training windows");
  Eigen::setNbThreads(1);  // OpenMP runs over groups; Eigen stays single-threaded

  const int G = data.num_groups();
  const std::int64_t N = data.num_windows();
  const int B = static_cast<int>(std::min<std::int64_t>(N, options.minibatch_size));
  const std::int64_t iters_per_epoch = (N + B - 1) / B;
  const std::int64_t total_iters = iters_per_epoch * options.max_epochs;
  const std::int64_t warmup_iters = iters_per_epoch * options.warmup_epochs;
  const int threads = ThreadCount(options.num_threads);
  const std::int64_t H = layout.num_hyper;

  std::vector<GpWorkspace> workspaces;
  workspaces.reserve(threads);
  for (int t = 0; t < threads; ++t) workspaces.emplace_back(config, B);
  std::vector<VectorXd> grads(threads, VectorXd::Zero(layout.size));
  VectorXd adam_m = VectorXd::Zero(std::int64_t{G} * H),
           adam_v = VectorXd::Zero(std::int64_t{G} * H);
  std::vector<int> adam_steps(G, 0), consecutive_failures(G, 0);
  std::vector<double> group_elbo(G, 0.0);
  std::vector<char> group_ok(G, 1);
  std::vector<GpEvalStatus> group_status(G);

  std::vector<std::int64_t> perm(N);
  for (std::int64_t i = 0; i < N; ++i) perm[i] = i;
  std::mt19937_64 rng(options.seed);

  GpParameters best = *params;
  const bool validate = static_cast<bool>(options.validation_nll);
  double best_val = std::numeric_limits<double>::infinity();
  int epochs_without_improvement = 0;
  summary.best_val_nll = std::numeric_limits<double>::quiet_NaN();
  summary.status = TrainStatus::kIterationLimit;
  std::int64_t iter = 0;

  for (int epoch = 1; epoch <= options.max_epochs; ++epoch) {
    const auto epoch_start = std::chrono::steady_clock::now();
    std::shuffle(perm.begin(), perm.end(), rng);
    double elbo_epoch = 0.0;
    int skipped_epoch = 0;
    double lr = 0.0;
    std::string failure;
    for (std::int64_t it = 0; it < iters_per_epoch; ++it, ++iter) {
      const std::int64_t begin = it * B;
      const int b = static_cast<int>(std::min<std::int64_t>(B, N - begin));
      const std::span<const std::int64_t> batch(perm.data() + begin, b);
      lr = iter < warmup_iters
               ? options.adam_learning_rate * static_cast<double>(iter + 1) /
                     static_cast<double>(warmup_iters)
               : options.adam_learning_rate * 0.5 *
                     (1.0 + std::cos(std::numbers::pi * static_cast<double>(iter - warmup_iters) /
                                     static_cast<double>(total_iters - warmup_iters)));
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
      for (int g = 0; g < G; ++g) {
        const int tid = omp_get_thread_num();
        GpWorkspace& ws = workspaces[tid];
        VectorXd& grad = grads[tid];
        GatherWindows(data, g, batch, ws.x.leftCols(b), ws.y.leftCols(b));
        double* theta = params->group(g);
        GpEvalStatus st = CalcGroupElbo(config, layout, theta, ws.x.leftCols(b), ws.y.leftCols(b),
                                        static_cast<double>(N), &ws, grad.data());
        if (st.ok) {
          group_elbo[g] = ws.elbo;
          const GpEvalStatus ng =
              ApplyNaturalGradientStep(config, layout, options.ngd_step_size, &ws, theta);
          st.cholesky_retries += ng.cholesky_retries;
          if (!ng.ok) {
            st.ok = false;
            st.message = ng.message;
          }
        }
        if (st.ok) {
          // Adam on GPyTorch's loss −ℒ̂/N (torch.optim.Adam's update).
          const int step = ++adam_steps[g];
          const double bc1 = 1.0 - std::pow(options.adam_beta1, step);
          const double bc2 = 1.0 - std::pow(options.adam_beta2, step);
          const double step_size = lr / bc1;
          const double inv_sqrt_bc2 = 1.0 / std::sqrt(bc2);
          double* m1 = adam_m.data() + std::int64_t{g} * H;
          double* m2 = adam_v.data() + std::int64_t{g} * H;
          const double scale = -1.0 / static_cast<double>(N);
          for (std::int64_t i = 0; i < H; ++i) {
            const double gi = scale * grad[i];
            m1[i] = options.adam_beta1 * m1[i] + (1.0 - options.adam_beta1) * gi;
            m2[i] = options.adam_beta2 * m2[i] + (1.0 - options.adam_beta2) * gi * gi;
            theta[i] -=
                step_size * m1[i] / (std::sqrt(m2[i]) * inv_sqrt_bc2 + options.adam_epsilon);
          }
        }
        group_ok[g] = st.ok ? 1 : 0;
        group_status[g] = std::move(st);
      }
      // Serial reductions: identical for any thread count.
      double elbo = 0.0;
      for (int g = 0; g < G; ++g) {
        summary.num_cholesky_retries += group_status[g].cholesky_retries;
        if (group_ok[g]) {
          consecutive_failures[g] = 0;
          elbo += group_elbo[g];
        } else {
          ++skipped_epoch;
          ++summary.num_skipped_updates;
          if (++consecutive_failures[g] >= options.max_consecutive_failures && failure.empty()) {
            failure = "group " + std::to_string(g) + " failed " +
                      std::to_string(consecutive_failures[g]) +
                      " consecutive updates: " + group_status[g].message;
          }
          elbo += group_elbo[g];  // its last good value
        }
      }
      elbo_epoch += elbo / static_cast<double>(N);
      if (!failure.empty()) break;
    }
    summary.iterations = iter;
    summary.epochs = epoch;
    EpochReport report;
    report.epoch = epoch;
    report.elbo_per_datum = elbo_epoch / static_cast<double>(iters_per_epoch);
    report.adam_learning_rate = lr;
    report.ngd_step_size = options.ngd_step_size;
    report.num_skipped_updates = skipped_epoch;
    report.val_nll = std::numeric_limits<double>::quiet_NaN();
    summary.final_elbo_per_datum = report.elbo_per_datum;
    if (!failure.empty()) {
      summary.status = TrainStatus::kFailed;
      summary.message = failure;
      if (validate && summary.best_epoch > 0) *params = best;
      break;
    }
    bool stop = false;
    if (validate) {
      report.val_nll = options.validation_nll(*params);
      if (report.val_nll < best_val - options.min_delta || summary.best_epoch == 0) {
        if (std::isfinite(report.val_nll)) {
          best_val = report.val_nll;
          summary.best_epoch = epoch;
          summary.best_val_nll = best_val;
          best = *params;
          epochs_without_improvement = 0;
        }
      } else if (++epochs_without_improvement >= options.patience) {
        stop = true;
      }
    } else {
      summary.best_epoch = epoch;
    }
    report.seconds = Seconds(epoch_start);
    if (options.progress) options.progress(report);
    if (stop) {
      summary.status = TrainStatus::kConverged;
      summary.message = "no validation improvement > " + std::to_string(options.min_delta) +
                        " for " + std::to_string(options.patience) + " epochs";
      break;
    }
  }
  if (validate && summary.best_epoch > 0 && summary.status != TrainStatus::kFailed) *params = best;
  summary.seconds = Seconds(start);
  return summary;
}

double CalcMeanNll(const GpParameters& params, const GpTrainingData& data,
                   std::span<const std::int64_t> windows, int num_threads) {
  const GpConfig& config = params.config();
  FORESIGHT_THROW_UNLESS(params.num_groups() == data.num_groups(), "group counts differ");
  FORESIGHT_THROW_UNLESS(!windows.empty(), "no windows");
  // Checked here: an exception must not leave the OpenMP region below.
  for (std::int64_t w : windows) {
    FORESIGHT_THROW_UNLESS(w >= 0 && w < data.num_windows(), "window index " + std::to_string(w));
  }
  FORESIGHT_THROW_UNLESS(
      config.input_size == data.input_size && config.output_size == data.output_size,
      "window sizes of config and data differ");
  const GpPredictor predictor(params);
  const int G = data.num_groups();
  std::vector<double> sums(G, 0.0);
#pragma omp parallel for schedule(dynamic, 1) num_threads(ThreadCount(num_threads))
  for (int g = 0; g < G; ++g) {
    GpPrediction p(config);
    MatrixXd X(config.input_size, 1), Y(config.output_size, 1);
    double sum = 0.0;
    for (std::int64_t w : windows) {
      GatherWindows(data, g, std::span<const std::int64_t>(&w, 1), X, Y);
      predictor.Predict(g, X.col(0), &p);
      sum -= p.LogDensity(Y.col(0));
    }
    sums[g] = sum;
  }
  double total = 0.0;
  for (double s : sums) total += s;
  return total / (static_cast<double>(G) * static_cast<double>(windows.size()) *
                  static_cast<double>(config.output_size));
}

}  // namespace foresight

namespace foresight {

double CalcMeanNll(const GpParameters& params, const GpTrainingData& data, int num_threads) {
  std::vector<std::int64_t> all(data.num_windows());
  for (std::int64_t i = 0; i < data.num_windows(); ++i) all[i] = i;
  return CalcMeanNll(params, data, all, num_threads);
}

}  // namespace foresight
