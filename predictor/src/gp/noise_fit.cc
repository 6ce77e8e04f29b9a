// Implementation of FitLowRankNoise (foresight/predictor/train.h): the ELBO's maximiser over a
// diagonal-plus-low-rank noise covariance for a trained body, by factor analysis.
#include <omp.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/train.h"
#include "gp/gp_internal.h"

namespace foresight {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

// −½ (log|Σ| + tr(Σ⁻¹ C)) for Σ = ΛΛᵀ + diag(ψ): the per-datum ELBO part that depends on Σ.
double FactorLogLikelihood(const MatrixXd& C, const MatrixXd& Lambda, const VectorXd& psi) {
  MatrixXd Sigma = Lambda * Lambda.transpose();
  Sigma.diagonal() += psi;
  const Eigen::LLT<MatrixXd> llt(Sigma);
  const double log_det = 2.0 * MatrixXd(llt.matrixL()).diagonal().array().log().sum();
  return -0.5 * (log_det + llt.solve(C).trace());
}

}  // namespace

FactorAnalysis FitFactorAnalysis(const Eigen::Ref<const MatrixXd>& C, int rank, double min_psi,
                                 int max_iterations, double tolerance) {
  const Index F = C.rows();
  FORESIGHT_THROW_UNLESS(C.cols() == F && rank > 0 && rank <= F && min_psi > 0,
                         "C must be square, 0 < rank <= F and min_psi > 0");
  FORESIGHT_THROW_UNLESS(C.allFinite(), "the covariance is not finite");
  // Start from the principal axes (probabilistic PCA): the rank largest eigenvalues above the
  // mean of the others.
  const Eigen::SelfAdjointEigenSolver<MatrixXd> eig(0.5 * (C + C.transpose()));
  const VectorXd lambda = eig.eigenvalues().reverse();
  const MatrixXd V = eig.eigenvectors().rowwise().reverse();
  const double rest = rank < F ? lambda.tail(F - rank).mean() : min_psi;
  FactorAnalysis fa;
  fa.loadings = V.leftCols(rank) *
                (lambda.head(rank).array() - rest).cwiseMax(0.0).sqrt().matrix().asDiagonal();
  fa.psi = (C.diagonal() - fa.loadings.rowwise().squaredNorm()).cwiseMax(min_psi);
  // EM (Rubin and Thayer 1982): E[z] = β y, β = Λᵀ Σ⁻¹; E[zzᵀ] = I − βΛ + β C βᵀ.
  double previous = FactorLogLikelihood(C, fa.loadings, fa.psi);
  for (fa.iterations = 1; fa.iterations <= max_iterations; ++fa.iterations) {
    MatrixXd Sigma = fa.loadings * fa.loadings.transpose();
    Sigma.diagonal() += fa.psi;
    const MatrixXd beta = Eigen::LLT<MatrixXd>(Sigma).solve(fa.loadings).transpose();
    const MatrixXd beta_c = beta * C;
    MatrixXd ezz = MatrixXd::Identity(rank, rank) - beta * fa.loadings;
    ezz.noalias() += beta_c * beta.transpose();
    fa.loadings = Eigen::LLT<MatrixXd>(ezz).solve(beta_c).transpose();
    fa.psi = (C.diagonal() - (fa.loadings.cwiseProduct(beta_c.transpose())).rowwise().sum())
                 .cwiseMax(min_psi);
    const double ll = FactorLogLikelihood(C, fa.loadings, fa.psi);
    const bool converged = std::abs(ll - previous) <= tolerance * std::max(1.0, std::abs(ll));
    previous = ll;
    if (converged) break;
  }
  fa.iterations = std::min(fa.iterations, max_iterations);
  fa.log_likelihood = previous;
  return fa;
}

GpParameters FitLowRankNoise(const GpParameters& params, const GpTrainingData& data, int rank,
                             int num_threads, int max_batch) {
  const GpConfig& config = params.config();
  FORESIGHT_THROW_UNLESS(config.noise_rank == 0, "the body already has low-rank noise");
  FORESIGHT_THROW_UNLESS(params.num_groups() == data.num_groups(), "group counts differ");
  FORESIGHT_THROW_UNLESS(
      config.input_size == data.input_size && config.output_size == data.output_size,
      "window sizes of config and data differ");
  FORESIGHT_THROW_UNLESS(data.num_windows() > 0 && max_batch > 0, "no windows");
  // σ_0² is one more direction of U.
  GpParameters out = WithNoiseModel(params, /*shared_noise=*/false, rank);
  const GpLayout& layout = params.layout();
  const Index F = config.output_size;
  const std::int64_t N = data.num_windows();
  const int B = static_cast<int>(std::min<std::int64_t>(N, max_batch));
  const int G = params.num_groups();
  std::vector<std::string> failures(G);
  Eigen::setNbThreads(1);
#pragma omp parallel for schedule(dynamic, 1) \
    num_threads(num_threads > 0 ? num_threads : omp_get_max_threads())
  for (int g = 0; g < G; ++g) {
    GpWorkspace ws(config, B);
    const double* theta = params.group(g);
    const GpConstBlockView v = params.view(g);
    const MatrixXd W = v.W();
    // S = Σ_n (r_n r_nᵀ + Wᵀ diag(σ²_n) W) + N ε_y I, in batches of the windows in order.
    MatrixXd scatter = MatrixXd::Zero(F, F);
    std::vector<std::int64_t> batch(B);
    for (std::int64_t begin = 0; begin < N; begin += B) {
      const int b = static_cast<int>(std::min<std::int64_t>(B, N - begin));
      for (int i = 0; i < b; ++i) batch[i] = begin + i;
      GatherWindows(data, g, std::span<const std::int64_t>(batch.data(), b), ws.x.leftCols(b),
                    ws.y.leftCols(b));
      const GpEvalStatus st = CalcGroupElbo(config, layout, theta, ws.x.leftCols(b),
                                            ws.y.leftCols(b), static_cast<double>(N), &ws, nullptr);
      if (!st.ok) {
        failures[g] = "group " + std::to_string(g) + ": " + st.message;
        break;
      }
      const auto resid = ws.resid.leftCols(b);
      scatter.selfadjointView<Eigen::Lower>().rankUpdate(resid);
      const VectorXd var_sum = ws.latent_var.leftCols(b).rowwise().sum();
      scatter.noalias() += W.transpose() * var_sum.asDiagonal() * W;
    }
    if (!failures[g].empty()) continue;
    scatter.triangularView<Eigen::StrictlyUpper>() = scatter.transpose();
    MatrixXd C = scatter / static_cast<double>(N);
    C.diagonal().array() += config.jitter_y;
    const FactorAnalysis fa = FitFactorAnalysis(C, rank, config.noise_floor + 1e-9);
    GpBlockView o = out.view(g);
    for (Index t = 0; t < F; ++t) {
      o.rho_t()(t) = internal::InverseSoftplus(std::max(fa.psi(t) - config.noise_floor, 1e-9));
    }
    o.U() = fa.loadings;
  }
  for (const std::string& f : failures) {
    if (!f.empty()) throw std::runtime_error("FitLowRankNoise: " + f);
  }
  return out;
}

}  // namespace foresight
