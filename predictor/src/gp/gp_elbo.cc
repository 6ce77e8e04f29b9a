// Implementation of the ELBO, its analytic gradients and the natural-gradient step of
// foresight/predictor/gp.h (gp-model.md 1, 2, 4, 5 and 6). Everything runs in preallocated
// workspace buffers: the hot loop allocates nothing.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <numbers>

#include "foresight/predictor/error.h"
#include "foresight/predictor/gp.h"
#include "gp/gp_internal.h"

namespace foresight {

using Eigen::Index;
using Eigen::Lower;
using Eigen::MatrixXd;
using Eigen::Upper;
using Eigen::VectorXd;
using internal::Logistic;
using internal::Softplus;

GpWorkspace::GpWorkspace(const GpConfig& config, int max_batch_in) : max_batch(max_batch_in) {
  FORESIGHT_THROW_UNLESS(max_batch_in > 0, "max_batch = " + std::to_string(max_batch_in));
  const GpLayout layout(config);
  const Index H = config.input_size, F = config.output_size, L = config.num_latents,
              M = config.num_inducing, B = max_batch_in, S = config.num_inducing_sets();
  kl = VectorXd::Zero(L);
  latent_mean = MatrixXd::Zero(L, B);
  latent_var = MatrixXd::Zero(L, B);
  task_mean = MatrixXd::Zero(F, B);
  task_var = MatrixXd::Zero(F, B);
  x = MatrixXd::Zero(H, B);
  y = MatrixXd::Zero(F, B);
  lambda_hat.assign(L, MatrixXd::Zero(M, M));
  h_hat = MatrixXd::Zero(M, L);
  lambda.assign(L, MatrixXd::Zero(M, M));
  h = MatrixXd::Zero(M, L);
  x_sqnorm = VectorXd::Zero(B);
  tau = VectorXd::Zero(F);
  const Index F_noise = config.noise_rank > 0 ? F : 0;
  for (auto* v : {&noise_cov, &noise_prec, &noise_grad}) *v = MatrixXd::Zero(F_noise, F_noise);
  w_prec = MatrixXd::Zero(config.noise_rank > 0 ? L : 0, F_noise);
  latent_var_sum = VectorXd::Zero(L);
  tmp_b = VectorXd::Zero(B);
  tmp_m = VectorXd::Zero(M);
  tmp_m2 = VectorXd::Zero(M);
  z_sqnorm.assign(S, VectorXd::Zero(M));
  cross.assign(S, MatrixXd::Zero(M, B));
  r2.assign(S, MatrixXd::Zero(M, B));
  zz.assign(S, MatrixXd::Zero(M, M));
  r2zz.assign(S, MatrixXd::Zero(M, M));
  for (auto* v : {&a, &phi, &chi}) v->assign(L, MatrixXd::Zero(M, B));
  zacc.assign(S, MatrixXd::Zero(M, B));
  for (auto* v : {&chol, &rinv, &phizz, &chizz, &q, &kinv}) v->assign(L, MatrixXd::Zero(M, M));
  g_uf = MatrixXd::Zero(M, B);
  for (auto* s : {&s1, &s2, &s3, &s4, &s5}) *s = MatrixXd::Zero(M, M);
  mu_bar = MatrixXd::Zero(F, B);
  resid = MatrixXd::Zero(F, B);
  mu_bar_latent = MatrixXd::Zero(L, B);
  new_m = MatrixXd::Zero(M, L);
  new_c.assign(L, MatrixXd::Zero(M, M));
  grad_scratch = VectorXd::Zero(layout.size);
}

namespace {

// Factorises A (lower triangle used) in place; original copied to `scratch` for retries.
int CholeskyInPlace(Eigen::Ref<MatrixXd> A, Eigen::Ref<MatrixXd> scratch, double retry_jitter,
                    int max_retries) {
  if (!A.allFinite()) return -1;
  scratch = A;
  for (int attempt = 0; attempt <= max_retries; ++attempt) {
    if (attempt > 0) {
      A = scratch;
      A.diagonal().array() += retry_jitter * std::pow(10.0, attempt - 1);
    }
    Eigen::LLT<Eigen::Ref<MatrixXd>, Lower> llt(A);
    if (llt.info() == Eigen::Success && A.diagonal().allFinite()) {
      A.triangularView<Eigen::StrictlyUpper>().setZero();
      return attempt;
    }
  }
  return -1;
}

// CholeskyInPlace with the config's retries, counted in *status; on failure *status says which
// latent's (none for latent < 0) which matrix (`what`) could not be factorised, and false is
// returned.
bool FactorizeOrReport(Eigen::Ref<MatrixXd> A, Eigen::Ref<MatrixXd> scratch, const GpConfig& config,
                       Index latent, const char* what, GpEvalStatus* status) {
  const int tries =
      CholeskyInPlace(A, scratch, config.cholesky_retry_jitter, config.cholesky_max_retries);
  if (tries < 0) {
    status->ok = false;
    status->message = (latent >= 0 ? "latent " + std::to_string(latent) + ": " : std::string()) +
                      what + " after " + std::to_string(config.cholesky_max_retries) +
                      " jitter retries";
    return false;
  }
  status->cholesky_retries += tries > 0 ? 1 : 0;
  return true;
}

// Sum of all entries of a ∘ b.
template <typename A, typename B>
double DotAll(const A& a, const B& b) {
  return a.cwiseProduct(b).sum();
}

}  // namespace

int CholeskyWithRetries(Eigen::Ref<MatrixXd> A, double retry_jitter, int max_retries) {
  MatrixXd scratch(A.rows(), A.cols());
  return CholeskyInPlace(A, scratch, retry_jitter, max_retries);
}

bool NaturalToMeanChol(const Eigen::Ref<const VectorXd>& h,
                       const Eigen::Ref<const MatrixXd>& Lambda, Eigen::Ref<VectorXd> m,
                       Eigen::Ref<MatrixXd> C) {
  const Index M = Lambda.rows();
  MatrixXd work = Lambda.reverse();
  MatrixXd scratch(M, M);
  if (CholeskyInPlace(work, scratch, 1e-8, 0) < 0) return false;
  // U = J L̃ J is upper with Λ = UUᵀ; Uᵀ = (J L̃ J)ᵀ is lower; C = U⁻ᵀ = (Uᵀ)⁻¹.
  scratch = work.reverse().transpose();  // Uᵀ, lower
  C.setIdentity();
  scratch.triangularView<Lower>().solveInPlace(C);
  C.triangularView<Eigen::StrictlyUpper>().setZero();
  m.noalias() = C.transpose() * h;
  m = C * VectorXd(m);
  return true;
}

GpEvalStatus CalcGroupElbo(const GpConfig& config, const GpLayout& layout, const double* theta,
                           const Eigen::Ref<const MatrixXd>& X, const Eigen::Ref<const MatrixXd>& Y,
                           double num_data, GpWorkspace* ws, double* grad_out) {
  const Index H = config.input_size, F = config.output_size, L = config.num_latents,
              M = config.num_inducing, S = config.num_inducing_sets();
  const Index B = X.cols();
  FORESIGHT_THROW_UNLESS(X.rows() == H && Y.rows() == F && Y.cols() == B,
                         "X must be H x B and Y F x B");
  FORESIGHT_THROW_UNLESS(B > 0 && B <= ws->max_batch, "batch size " + std::to_string(B));
  FORESIGHT_THROW_UNLESS(ws->kl.size() == L && ws->tau.size() == F, "workspace of another config");
  GpEvalStatus status;
  ws->batch = static_cast<int>(B);
  ws->elbo = std::numeric_limits<double>::quiet_NaN();
  const double kappa = num_data / static_cast<double>(B);
  const GpConstBlockView v(config, layout, theta);
  double* grad = grad_out != nullptr ? grad_out : ws->grad_scratch.data();
  Eigen::Map<VectorXd> grad_all(grad, layout.size);
  grad_all.setZero();
  GpBlockView gv(config, layout, grad);
  const bool whitened = config.whitened;

  // ---- Forward: distances (one GEMM per inducing set).
  auto x_sqnorm = ws->x_sqnorm.head(B);
  x_sqnorm = X.colwise().squaredNorm().transpose();
  for (Index s = 0; s < S; ++s) {
    const auto Z = v.Z(static_cast<int>(s));
    ws->z_sqnorm[s] = Z.colwise().squaredNorm().transpose();
    auto cross = ws->cross[s].leftCols(B);
    auto r2 = ws->r2[s].leftCols(B);
    cross.noalias() = Z.transpose() * X;
    r2.array() = ((-2.0 * cross.array()).colwise() + ws->z_sqnorm[s].array()).rowwise() +
                 x_sqnorm.transpose().array();
    r2 = r2.cwiseMax(0.0);
    ws->zz[s].noalias() = Z.transpose() * Z;
    ws->r2zz[s].array() =
        ((-2.0 * ws->zz[s].array()).colwise() + ws->z_sqnorm[s].array()).rowwise() +
        ws->z_sqnorm[s].transpose().array();
    ws->r2zz[s] = ws->r2zz[s].cwiseMax(0.0);
    ws->r2zz[s].diagonal().setZero();
  }

  // ---- Forward: per latent.
  double kl_sum = 0.0;
  for (Index l = 0; l < L; ++l) {
    const Index s = config.shared_inducing ? 0 : l;
    const double ell = Softplus(v.rho_l()(l)), sc = Softplus(v.rho_s()(l));
    double lin = 0.0;
    if (config.linear_term) {
      lin = Softplus(v.rho_v()(l));
      if (config.scaled_linear) lin *= Softplus(v.rho_o()(l));
    }
    const double c = v.c()(l);
    auto A = ws->a[l].leftCols(B);
    auto Kuf = ws->g_uf.leftCols(B);
    auto phi = ws->phi[l].leftCols(B);
    auto chi = ws->chi[l].leftCols(B);
    const auto cross = ws->cross[s].leftCols(B);
    internal::EvalStationary(config.kernel, sc, ell, ws->r2[s].leftCols(B), phi, chi);
    Kuf = sc * phi;
    if (lin != 0.0) Kuf += lin * cross;
    internal::EvalStationary(config.kernel, sc, ell, ws->r2zz[s], ws->phizz[l], ws->chizz[l]);
    MatrixXd& R = ws->chol[l];
    R = sc * ws->phizz[l];
    if (lin != 0.0) R += lin * ws->zz[s];
    R.diagonal().array() += config.jitter_u;
    if (!FactorizeOrReport(R, ws->s1, config, l,
                           "K_uu = k(Z, Z) + jitter is not positive definite or not finite",
                           &status)) {
      return status;
    }
    const auto C = v.C(static_cast<int>(l));
    const auto m = v.m().col(l);
    // R⁻¹ explicitly (M³/3): the M x B products below are then plain GEMMs, which Eigen runs
    // much faster than triangular solves with many right-hand sides.
    MatrixXd& Rinv = ws->rinv[l];
    Rinv.setIdentity();
    R.triangularView<Lower>().solveInPlace(Rinv);
    auto qn = ws->tmp_b.head(B);
    if (whitened) {
      A.noalias() = Rinv * Kuf;  // A = R⁻¹ K_uf
      qn = A.colwise().squaredNorm().transpose();
    } else {
      MatrixXd& Kinv = ws->kinv[l];
      Kinv.noalias() = Rinv.transpose() * Rinv;
      A.noalias() = Kinv * Kuf;  // α = K⁻¹ K_uf
      qn = Kuf.cwiseProduct(A).colwise().sum().transpose();
    }
    auto mu = ws->latent_mean.row(l).head(B);
    double log_det_c = 0.0;
    for (Index i = 0; i < M; ++i) log_det_c += std::log(std::abs(C(i, i)));
    if (whitened) {
      mu.noalias() = m.transpose() * A;
      mu.array() += c;
      double c_sqnorm = 0.0;  // ‖tril(C)‖²: the upper part is masked, as in GPyTorch
      for (Index j = 0; j < M; ++j) c_sqnorm += C.col(j).tail(M - j).squaredNorm();
      ws->kl(l) = 0.5 * (c_sqnorm + m.squaredNorm() - static_cast<double>(M) - 2.0 * log_det_c);
    } else {
      Eigen::VectorXd& delta = ws->tmp_m;
      delta = m.array() - c;
      mu.noalias() = delta.transpose() * A;
      mu.array() += c;
      ws->s2 = C.triangularView<Lower>();
      R.triangularView<Lower>().solveInPlace(ws->s2);
      ws->tmp_m2 = delta;
      R.triangularView<Lower>().solveInPlace(ws->tmp_m2);
      const double log_det_r = R.diagonal().array().log().sum();
      ws->kl(l) = 0.5 * (ws->s2.squaredNorm() + ws->tmp_m2.squaredNorm() - static_cast<double>(M) +
                         2.0 * log_det_r - 2.0 * log_det_c);
    }
    kl_sum += ws->kl(l);
    auto T = ws->g_uf.leftCols(B);  // K_uf is no longer needed
    T.noalias() = C.transpose().triangularView<Upper>() * A;
    auto var = ws->latent_var.row(l).head(B);
    var = (sc + config.jitter_f) - qn.transpose().array();
    if (lin != 0.0) var.array() += lin * x_sqnorm.transpose().array();
    var += T.colwise().squaredNorm();
  }

  // ---- Task level: marginals, ELL.
  const double sigma0 = config.shared_noise ? Softplus(v.rho_0()) + config.noise_floor : 0.0;
  for (Index t = 0; t < F; ++t) ws->tau(t) = Softplus(v.rho_t()(t)) + config.noise_floor + sigma0;
  const auto W = v.W();
  auto task_mean = ws->task_mean.leftCols(B);
  auto task_var = ws->task_var.leftCols(B);
  const auto latent_mean = ws->latent_mean.leftCols(B);
  const auto latent_var = ws->latent_var.leftCols(B);
  task_mean.noalias() = W.transpose() * latent_mean;
  task_var.noalias() = W.array().square().matrix().transpose() * latent_var;
  task_var.array() += config.jitter_y;
  auto resid = ws->resid.leftCols(B);
  resid = Y - task_mean;
  auto mu_bar = ws->mu_bar.leftCols(B);
  auto W_bar = gv.W();
  auto tau_bar = gv.rho_t();  // holds τ̄ first, converted to ρ̄ below
  const double log2pi = std::log(2.0 * std::numbers::pi);
  const bool low_rank = config.noise_rank > 0;
  double ell_sum = 0.0;
  if (!low_rank) {
    for (Index t = 0; t < F; ++t) {
      const double tau = ws->tau(t);
      const double sq = resid.row(t).squaredNorm() + task_var.row(t).sum();
      ell_sum += -0.5 * static_cast<double>(B) * (log2pi + std::log(tau)) - sq / (2.0 * tau);
      tau_bar(t) = -0.5 * kappa * (static_cast<double>(B) / tau - sq / (tau * tau));
    }
  } else {
    // Σ = diag(τ) + U Uᵀ. With the latents independent under q,
    //   Σ_n ELL_n = −½ [B (F log 2π + log|Σ|) + tr(Σ⁻¹ S)],
    //   S = Σ_n r_n r_nᵀ + Wᵀ diag(Σ_n σ²_ln) W + B ε_y I,
    // and ∂/∂Σ = −½ (B Σ⁻¹ − Σ⁻¹ S Σ⁻¹): the diagonal case with Σ⁻¹ for diag(1/τ).
    const auto U = v.U();
    MatrixXd& Sigma = ws->noise_cov;
    Sigma.setZero();
    Sigma.selfadjointView<Lower>().rankUpdate(U);
    Sigma.triangularView<Eigen::StrictlyUpper>() = Sigma.transpose();
    Sigma.diagonal() += ws->tau;
    MatrixXd& Prec = ws->noise_prec;
    Prec = Sigma;
    if (!FactorizeOrReport(Prec, ws->noise_grad, config, -1,
                           "the noise covariance diag(tau) + U U^T is not positive definite",
                           &status)) {
      return status;
    }
    const double log_det = 2.0 * Prec.diagonal().array().log().sum();
    ws->noise_grad.setIdentity();  // Σ⁻¹ = L⁻ᵀ L⁻¹
    Prec.triangularView<Lower>().solveInPlace(ws->noise_grad);
    Prec.noalias() = ws->noise_grad.transpose() * ws->noise_grad;
    mu_bar.noalias() = Prec * resid;  // Σ⁻¹ r_n (κ applied below)
    ws->w_prec.noalias() = W * Prec;
    Eigen::VectorXd& var_sum = ws->latent_var_sum;
    var_sum = latent_var.rowwise().sum();
    const double quad = DotAll(resid, mu_bar) + DotAll(var_sum.asDiagonal() * ws->w_prec, W) +
                        static_cast<double>(B) * config.jitter_y * Prec.trace();
    ell_sum = -0.5 * (static_cast<double>(B) * (static_cast<double>(F) * log2pi + log_det) + quad);
    // Σ⁻¹ S Σ⁻¹ = (Σ⁻¹R)(Σ⁻¹R)ᵀ + (WΣ⁻¹)ᵀ diag(var_sum) (WΣ⁻¹) + B ε_y Σ⁻².
    MatrixXd& G = ws->noise_grad;
    G.noalias() = mu_bar * mu_bar.transpose();
    G.noalias() += ws->w_prec.transpose() * var_sum.asDiagonal() * ws->w_prec;
    G.noalias() += (static_cast<double>(B) * config.jitter_y) * Prec * Prec;
    G -= static_cast<double>(B) * Prec;
    G *= 0.5 * kappa;  // G = ∂(κ Σ ELL)/∂Σ
    tau_bar = G.diagonal();
    gv.U().noalias() = 2.0 * G * U;
  }
  ws->ell = ell_sum;
  const double elbo = kappa * ell_sum - kl_sum;
  if (!std::isfinite(elbo)) {
    status.ok = false;
    status.message = "the ELBO is not finite";
    return status;
  }

  // ---- Backward: task level.
  auto mu_bar_latent = ws->mu_bar_latent.leftCols(B);
  if (!low_rank) {
    mu_bar = resid;
    for (Index t = 0; t < F; ++t) mu_bar.row(t) *= kappa / ws->tau(t);
  } else {
    mu_bar *= kappa;
  }
  mu_bar_latent.noalias() = W * mu_bar;
  W_bar.noalias() = latent_mean * mu_bar.transpose();
  for (Index l = 0; l < L; ++l) {
    const double var_sum = latent_var.row(l).sum();
    if (!low_rank) {
      for (Index t = 0; t < F; ++t) W_bar(l, t) -= kappa / ws->tau(t) * W(l, t) * var_sum;
    } else {
      W_bar.row(l) -= (kappa * var_sum) * ws->w_prec.row(l);
    }
  }
  double tau_bar_sum = 0.0;
  for (Index t = 0; t < F; ++t) {
    tau_bar_sum += tau_bar(t);
    tau_bar(t) *= Logistic(v.rho_t()(t));
  }
  gv.rho_0() = config.shared_noise ? tau_bar_sum * Logistic(v.rho_0()) : 0.0;

  // ---- Backward: per latent.
  const double x_sqnorm_sum = x_sqnorm.sum();
  for (Index l = 0; l < L; ++l) {
    const Index s = config.shared_inducing ? 0 : l;
    const double ell = Softplus(v.rho_l()(l));
    double lin = 0.0;
    if (config.linear_term) {
      lin = Softplus(v.rho_v()(l));
      if (config.scaled_linear) lin *= Softplus(v.rho_o()(l));
    }
    const double c = v.c()(l);
    double P_ll = 0.0;  // (W Σ⁻¹ Wᵀ)_ll
    if (!low_rank) {
      for (Index t = 0; t < F; ++t) P_ll += W(l, t) * W(l, t) / ws->tau(t);
    } else {
      P_ll = ws->w_prec.row(l).dot(W.row(l));
    }
    const double var_bar = -0.5 * kappa * P_ll;  // σ̄²_ln, the same for every n
    const auto C = v.C(static_cast<int>(l));
    const auto m = v.m().col(l);
    const MatrixXd& R = ws->chol[l];
    auto A = ws->a[l].leftCols(B);  // α when unwhitened
    const MatrixXd& Rinv = ws->rinv[l];
    auto phi = ws->phi[l].leftCols(B);
    auto chi = ws->chi[l].leftCols(B);
    const auto mub = mu_bar_latent.row(l);
    auto Guf = ws->g_uf.leftCols(B);
    MatrixXd& Q = ws->q[l];
    MatrixXd& Guu = ws->s4;
    Eigen::VectorXd& g = ws->tmp_m;
    g.noalias() = A * mub.transpose();  // A μ̄ (α μ̄)
    Q.setZero();
    Q.selfadjointView<Lower>().rankUpdate(A);
    Q.triangularView<Eigen::StrictlyUpper>() = Q.transpose();
    auto m_bar = gv.m().col(l);
    auto C_bar = gv.C(static_cast<int>(l));
    double c_bar = mub.sum();
    MatrixXd& Lh = ws->lambda_hat[l];
    auto hh = ws->h_hat.col(l);
    if (whitened) {
      m_bar = g - m;
      // C̄ = tril(2σ̄² Q C − C + C⁻ᵀ); tril(C⁻ᵀ) = diag(1/C_ii).
      ws->s1.noalias() = (2.0 * var_bar) * Q * C.triangularView<Lower>();
      C_bar = ws->s1.triangularView<Lower>();
      for (Index j = 0; j < M; ++j) C_bar.col(j).tail(M - j) -= C.col(j).tail(M - j);
      for (Index i = 0; i < M; ++i) C_bar(i, i) += 1.0 / C(i, i);
      // NG targets: Λ̂ = I − 2σ̄² Q, ĥ = A μ̄ − 2σ̄² Q m.
      Lh = (-2.0 * var_bar) * Q;
      Lh.diagonal().array() += 1.0;
      hh = g;
      hh.noalias() -= (2.0 * var_bar) * Q * m;
      // Ā = m μ̄ᵀ + 2σ̄² (S − I) A, so K̄_uf = R⁻ᵀĀ = β μ̄ᵀ + P A with β = R⁻ᵀ m and
      // P = 2σ̄² R⁻ᵀ (S − I): one GEMM.
      ws->s2.noalias() = C.triangularView<Lower>() * C.transpose();  // S
      ws->s2.diagonal().array() -= 1.0;                              // S − I
      MatrixXd& P = ws->s3;
      P.noalias() = (2.0 * var_bar) * Rinv.transpose() * ws->s2;
      Eigen::VectorXd& beta = ws->tmp_m2;
      beta.noalias() = Rinv.transpose() * m;
      Guf.noalias() = P * A;
      Guf.noalias() += beta * mub;
      // R̄ = −tril(K̄_uf Aᵀ) with K̄_uf Aᵀ = β gᵀ + P Q (no M x B product needed);
      // K̄_uu = sym(R⁻ᵀ Φ(Rᵀ R̄) R⁻¹) (Murray 2016).
      ws->s1.noalias() = -P * Q;
      ws->s1.noalias() -= beta * g.transpose();
      ws->s1.triangularView<Eigen::StrictlyUpper>().setZero();
      ws->s2.noalias() = R.transpose().triangularView<Upper>() * ws->s1;
      ws->s2.triangularView<Eigen::StrictlyUpper>().setZero();
      ws->s2.diagonal() *= 0.5;
      ws->s1.noalias() = Rinv.transpose() * ws->s2;
      ws->s2.noalias() = ws->s1 * Rinv;
      Guu = 0.5 * (ws->s2 + ws->s2.transpose());
    } else {
      const MatrixXd& Kinv = ws->kinv[l];
      Eigen::VectorXd& delta = ws->tmp_m2;
      delta = m.array() - c;
      // β = K⁻¹ δ (in s5's first column; s5 is free until the kernel chain rule).
      auto beta_v = ws->s5.col(0);
      beta_v.noalias() = Kinv * delta;
      c_bar += -g.sum() + beta_v.sum();
      m_bar = g - beta_v;
      MatrixXd& Gamma = ws->s3;
      Gamma = var_bar * Q;
      MatrixXd& KS = ws->s1;  // K⁻¹ S
      ws->s2.noalias() = C.triangularView<Lower>() * C.transpose();
      KS.noalias() = Kinv * ws->s2;
      // C̄ = tril(2ΓC − K⁻¹C) + diag(1/C_ii).
      ws->s2.noalias() = (2.0 * Gamma - Kinv) * C.triangularView<Lower>();
      C_bar = ws->s2.triangularView<Lower>();
      for (Index i = 0; i < M; ++i) C_bar(i, i) += 1.0 / C(i, i);
      // NG: Λ̂ = K⁻¹ − 2Γ, ĥ = c K⁻¹ 1 + g − 2Γ m.
      Lh = Kinv - 2.0 * Gamma;
      hh = c * Kinv.rowwise().sum() + g;
      hh.noalias() -= 2.0 * Gamma * m;
      // K̄_uf = β μ̄ᵀ + 2σ̄² (K⁻¹Sα − α).
      Guf.noalias() = KS * A;
      Guf -= A;
      Guf *= 2.0 * var_bar;
      Guf.noalias() += beta_v * mub;
      // K̄_uu = −sym(g βᵀ) + Γ − (X + Xᵀ) − ½K⁻¹ + ½ K⁻¹SK⁻¹ + ½ββᵀ, X = K⁻¹SΓ.
      ws->s2.noalias() = KS * Gamma;
      Guu = Gamma - ws->s2 - ws->s2.transpose() - 0.5 * Kinv;
      Guu.noalias() += 0.5 * KS * Kinv;
      Guu.noalias() -= 0.5 * (g * beta_v.transpose() + beta_v * g.transpose());
      Guu.noalias() += 0.5 * beta_v * beta_v.transpose();
      ws->s2 = 0.5 * (Guu + Guu.transpose());
      Guu = ws->s2;
    }
    C_bar.triangularView<Eigen::StrictlyUpper>().setZero();
    gv.c()(l) = c_bar;

    // Kernel chain rule (gp-model.md 5d), K_uf block then K_uu block, plus the diagonal d.
    const auto cross = ws->cross[s].leftCols(B);
    const auto r2 = ws->r2[s].leftCols(B);
    const auto Z = v.Z(static_cast<int>(s));
    auto Z_bar = gv.Z(static_cast<int>(s));
    double s_bar = DotAll(Guf, phi) + static_cast<double>(B) * var_bar;
    double v_bar = 0.0;
    if (lin != 0.0) v_bar = DotAll(Guf, cross) + var_bar * x_sqnorm_sum;
    phi = Guf.cwiseProduct(chi);  // E (φ no longer needed)
    double l_bar = -2.0 / ell * DotAll(phi, r2);
    // Z̄ += 2 Z diag(E 1) + X (v Ḡ − 2E)ᵀ
    Eigen::VectorXd& e_rows = ws->tmp_m2;
    e_rows = phi.rowwise().sum();
    // The X (v Ḡ − 2E)ᵀ part is summed over the latents of the set first: one GEMM per set.
    auto zacc = ws->zacc[s].leftCols(B);
    const bool first_of_set = config.shared_inducing ? l == 0 : true;
    if (first_of_set) {
      zacc = lin * Guf - 2.0 * phi;
    } else {
      zacc += lin * Guf - 2.0 * phi;
    }
    Z_bar += 2.0 * (Z * e_rows.asDiagonal());
    // K_uu block (symmetric): Z̄ += 4 Z diag(Eu 1) + Z (2v Ḡ − 4 Eu).
    s_bar += DotAll(Guu, ws->phizz[l]);
    if (lin != 0.0) v_bar += DotAll(Guu, ws->zz[s]);
    ws->s5 = Guu.cwiseProduct(ws->chizz[l]);  // Eu
    l_bar += -2.0 / ell * DotAll(ws->s5, ws->r2zz[s]);
    e_rows = ws->s5.rowwise().sum();
    ws->s2 = (2.0 * lin) * Guu - 4.0 * ws->s5;
    Z_bar.noalias() += Z * ws->s2;
    Z_bar += 4.0 * (Z * e_rows.asDiagonal());
    gv.rho_l()(l) = l_bar * Logistic(v.rho_l()(l));
    gv.rho_s()(l) = s_bar * Logistic(v.rho_s()(l));
    if (config.linear_term) {
      if (config.scaled_linear) {
        const double o = Softplus(v.rho_o()(l)), vp = Softplus(v.rho_v()(l));
        gv.rho_o()(l) = v_bar * vp * Logistic(v.rho_o()(l));
        gv.rho_v()(l) = v_bar * o * Logistic(v.rho_v()(l));
      } else {
        gv.rho_v()(l) = v_bar * Logistic(v.rho_v()(l));
      }
    }
  }
  for (Index s = 0; s < S; ++s) {
    gv.Z(static_cast<int>(s)).noalias() += X * ws->zacc[s].leftCols(B).transpose();
  }
  if (!grad_all.allFinite()) {
    status.ok = false;
    status.message = "a gradient is not finite";
    return status;
  }
  ws->elbo = elbo;
  return status;
}

GpEvalStatus ApplyNaturalGradientStep(const GpConfig& config, const GpLayout& layout, double gamma,
                                      GpWorkspace* ws, double* theta) {
  GpEvalStatus status;
  const Index L = config.num_latents;
  GpBlockView v(config, layout, theta);
  for (Index l = 0; l < L; ++l) {
    const auto C = v.C(static_cast<int>(l));
    const auto m = v.m().col(l);
    // Current Λ = C⁻ᵀ C⁻¹, h = Λ m.
    MatrixXd& Cinv = ws->s1;
    Cinv.setIdentity();
    C.triangularView<Lower>().solveInPlace(Cinv);
    MatrixXd& Lambda = ws->lambda[l];
    Lambda.noalias() = Cinv.transpose() * Cinv;
    auto h = ws->h.col(l);
    h.noalias() = Lambda * m;
    Lambda = (1.0 - gamma) * Lambda + gamma * ws->lambda_hat[l];
    ws->s2 = 0.5 * (Lambda + Lambda.transpose());
    Lambda = ws->s2;
    h = (1.0 - gamma) * h + gamma * ws->h_hat.col(l);
    if (!Lambda.allFinite() || !h.allFinite()) {
      status.ok = false;
      status.message = "latent " + std::to_string(l) + ": natural parameters are not finite";
      return status;
    }
    // Reversal-Cholesky map to (m, C), in workspace buffers.
    MatrixXd& work = ws->s3;
    work = Lambda.reverse();
    if (!FactorizeOrReport(work, ws->s4, config, l,
                           "the updated precision is not positive definite", &status)) {
      return status;
    }
    ws->s4 = work.reverse().transpose();  // Uᵀ, lower
    MatrixXd& Cn = ws->new_c[l];
    Cn.setIdentity();
    ws->s4.triangularView<Lower>().solveInPlace(Cn);
    Cn.triangularView<Eigen::StrictlyUpper>().setZero();
    ws->tmp_m.noalias() = Cn.transpose() * h;
    ws->new_m.col(l).noalias() = Cn.triangularView<Lower>() * ws->tmp_m;
  }
  if (!ws->new_m.allFinite()) {
    status.ok = false;
    status.message = "the updated variational mean is not finite";
    return status;
  }
  v.m() = ws->new_m;
  for (Index l = 0; l < L; ++l) v.C(static_cast<int>(l)) = ws->new_c[l];
  return status;
}

}  // namespace foresight
