// Implementation of the predictive distribution of foresight/predictor/gp.h (gp-model.md 3).
#include <Eigen/Cholesky>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "foresight/predictor/error.h"
#include "foresight/predictor/gp.h"
#include "gp/gp_internal.h"

namespace foresight {

using Eigen::Index;
using Eigen::Lower;
using Eigen::MatrixXd;
using Eigen::Upper;
using Eigen::VectorXd;

GpPrediction::GpPrediction(const GpConfig& config) {
  const Index L = config.num_latents, F = config.output_size, M = config.num_inducing;
  latent_mean = VectorXd::Zero(L);
  latent_var = VectorXd::Zero(L);
  mean = VectorXd::Zero(F);
  psi = MatrixXd::Zero(F, L);
  noise_var = VectorXd::Zero(F);
  noise_factor = MatrixXd::Zero(F, config.noise_rank);
  jitter_y = config.jitter_y;
  for (auto* v :
       {&scratch_zx, &scratch_r2, &scratch_k, &scratch_phi, &scratch_chi, &scratch_omega_k}) {
    *v = VectorXd::Zero(M);
  }
}

namespace {

// P Pᵀ from one triangle, mirrored: a plain GEMM with FMA need not give a bit-symmetric result.
MatrixXd SymmetricGram(const MatrixXd& P) {
  MatrixXd out = MatrixXd::Zero(P.rows(), P.rows());
  out.selfadjointView<Eigen::Lower>().rankUpdate(P);
  out.triangularView<Eigen::StrictlyUpper>() = out.transpose();
  return out;
}

// The whole low-rank part of Cov[y*], [psi, U] (F x (L + r); never empty, L >= 1).
MatrixXd StackFactors(const GpPrediction& p) {
  MatrixXd P(p.psi.rows(), p.psi.cols() + p.noise_factor.cols());
  P << p.psi, p.noise_factor;
  return P;
}

}  // namespace

MatrixXd GpPrediction::CovF() const {
  MatrixXd cov = SymmetricGram(psi);
  cov.diagonal().array() += jitter_y;
  return cov;
}

MatrixXd GpPrediction::CovY() const {
  MatrixXd cov = SymmetricGram(StackFactors(*this));
  cov.diagonal().array() += jitter_y;
  cov.diagonal() += noise_var;
  return cov;
}

double GpPrediction::LogDensity(const Eigen::Ref<const VectorXd>& y) const {
  const Index F = mean.size();
  FORESIGHT_THROW_UNLESS(y.size() == F, "y has size " + std::to_string(y.size()));
  const VectorXd d_inv = (noise_var.array() + jitter_y).inverse();
  const VectorXd r = y - mean;
  const MatrixXd P = StackFactors(*this);
  MatrixXd K = MatrixXd::Identity(P.cols(), P.cols());
  K.noalias() += P.transpose() * d_inv.asDiagonal() * P;
  Eigen::LLT<MatrixXd> llt(K);
  const VectorXd u = P.transpose() * d_inv.cwiseProduct(r);
  const double quad = r.dot(d_inv.cwiseProduct(r)) - u.dot(llt.solve(u));
  const double log_det = -d_inv.array().log().sum() +
                         2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
  return -0.5 * (static_cast<double>(F) * std::log(2.0 * std::numbers::pi) + log_det + quad);
}

void GpPrediction::Sample(std::mt19937_64* rng, bool with_noise, Eigen::Ref<VectorXd> out) const {
  std::normal_distribution<double> normal;
  const Index F = mean.size(), L = psi.cols();
  out = mean;
  for (Index l = 0; l < L; ++l) out += normal(*rng) * psi.col(l);
  if (with_noise) {
    for (Index j = 0; j < noise_factor.cols(); ++j) out += normal(*rng) * noise_factor.col(j);
  }
  for (Index t = 0; t < F; ++t) {
    const double var = jitter_y + (with_noise ? noise_var(t) : 0.0);
    out(t) += std::sqrt(var) * normal(*rng);
  }
}

void GpPrediction::SampleIndependent(std::mt19937_64* rng, Eigen::Ref<VectorXd> out) const {
  std::normal_distribution<double> normal;
  const Index F = mean.size();
  const MatrixXd P = StackFactors(*this);
  for (Index t = 0; t < F; ++t) {
    const double var = P.row(t).squaredNorm() + jitter_y + noise_var(t);
    out(t) = mean(t) + std::sqrt(var) * normal(*rng);
  }
}

GpPredictor::GpPredictor(const GpParameters& params)
    : config_(params.config()), num_groups_(params.num_groups()) {
  const Index H = config_.input_size, L = config_.num_latents, M = config_.num_inducing,
              S = config_.num_inducing_sets();
  groups_.resize(num_groups_);
  MatrixXd K(M, M), R(M, M), Sm(M, M), Kinv(M, M), tmp(M, M);
  VectorXd r2zz(M), phi(M), chi(M);
  for (int g = 0; g < num_groups_; ++g) {
    const GpConstBlockView v = params.view(g);
    const GpHyper hp = CalcGpHyper(config_, v);
    Group& G = groups_[g];
    G.Z.resize(H, S * M);
    for (Index s = 0; s < S; ++s) G.Z.middleCols(s * M, M) = v.Z(static_cast<int>(s));
    G.z_sqnorm = G.Z.colwise().squaredNorm().transpose();
    G.c = v.c();
    G.lengthscale = hp.lengthscale;
    G.scale = hp.scale;
    G.linear = hp.linear;
    G.W = v.W();
    G.tau = hp.tau;
    G.U = hp.noise_factor;
    G.beta.resize(M, L);
    G.omega.assign(L, MatrixXd::Zero(M, M));
    for (Index l = 0; l < L; ++l) {
      const Index s = config_.shared_inducing ? 0 : l;
      const auto Z = G.Z.middleCols(s * M, M);
      const MatrixXd zz = Z.transpose() * Z;
      MatrixXd r2 =
          ((-2.0 * zz.array()).colwise() + G.z_sqnorm.segment(s * M, M).array()).rowwise() +
          G.z_sqnorm.segment(s * M, M).transpose().array();
      r2 = r2.cwiseMax(0.0);
      r2.diagonal().setZero();
      MatrixXd phim(M, M), chim(M, M);
      internal::EvalStationary(config_.kernel, hp.scale(l), hp.lengthscale(l), r2, phim, chim);
      K = hp.scale(l) * phim + hp.linear(l) * zz;
      K.diagonal().array() += config_.jitter_u;
      R = K;
      if (CholeskyWithRetries(R, config_.cholesky_retry_jitter, config_.cholesky_max_retries) < 0) {
        throw std::runtime_error("GpPredictor: group " + std::to_string(g) + ", latent " +
                                 std::to_string(l) + ": K_uu is not positive definite");
      }
      const auto C = v.C(static_cast<int>(l));
      Sm.noalias() = C.triangularView<Lower>() * C.transpose();
      if (config_.whitened) {
        // β = R⁻ᵀ m, Ω = R⁻ᵀ (S − I) R⁻¹.
        G.beta.col(l) = v.m().col(l);
        R.transpose().triangularView<Upper>().solveInPlace(G.beta.col(l));
        tmp = Sm;
        tmp.diagonal().array() -= 1.0;
        R.transpose().triangularView<Upper>().solveInPlace(tmp);
        tmp.transposeInPlace();
        R.transpose().triangularView<Upper>().solveInPlace(tmp);
      } else {
        // β = K⁻¹ δ, Ω = K⁻¹ S K⁻¹ − K⁻¹.
        Kinv.setIdentity();
        R.triangularView<Lower>().solveInPlace(Kinv);
        R.transpose().triangularView<Upper>().solveInPlace(Kinv);
        G.beta.col(l) = Kinv * (v.m().col(l).array() - G.c(l)).matrix();
        tmp = Kinv * Sm * Kinv - Kinv;
      }
      G.omega[l] = 0.5 * (tmp + tmp.transpose());
    }
  }
}

void GpPredictor::Predict(int g, const Eigen::Ref<const VectorXd>& x, GpPrediction* out) const {
  FORESIGHT_THROW_UNLESS(g >= 0 && g < num_groups_, "group " + std::to_string(g));
  FORESIGHT_THROW_UNLESS(x.size() == config_.input_size, "x has size " + std::to_string(x.size()));
  const Group& G = groups_[g];
  const Index L = config_.num_latents, M = config_.num_inducing;
  const double x_sqnorm = x.squaredNorm();
  for (Index l = 0; l < L; ++l) {
    const Index s = config_.shared_inducing ? 0 : l;
    if (l == 0 || !config_.shared_inducing) {
      out->scratch_zx.noalias() = G.Z.middleCols(s * M, M).transpose() * x;
      out->scratch_r2 =
          ((G.z_sqnorm.segment(s * M, M).array() + x_sqnorm) - 2.0 * out->scratch_zx.array())
              .cwiseMax(0.0)
              .matrix();
    }
    internal::EvalStationary(config_.kernel, G.scale(l), G.lengthscale(l), out->scratch_r2,
                             out->scratch_phi, out->scratch_chi);
    out->scratch_k = G.scale(l) * out->scratch_phi + G.linear(l) * out->scratch_zx;
    out->latent_mean(l) = G.c(l) + out->scratch_k.dot(G.beta.col(l));
    out->scratch_omega_k.noalias() = G.omega[l] * out->scratch_k;
    const double var = G.scale(l) + G.linear(l) * x_sqnorm + config_.jitter_f +
                       out->scratch_k.dot(out->scratch_omega_k);
    out->latent_var(l) = std::max(0.0, var);
  }
  out->mean.noalias() = G.W.transpose() * out->latent_mean;
  out->psi = G.W.transpose() * out->latent_var.cwiseSqrt().asDiagonal();
  out->noise_var = G.tau;
  out->noise_factor = G.U;
  out->jitter_y = config_.jitter_y;
}

}  // namespace foresight
