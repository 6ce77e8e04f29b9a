// The batched sparse-variational LMC Gaussian process (../shared/spec/gp-model.md).
//
// One *group* g (a joint dimension) maps H past values x ∈ R^H to F future values y ∈ R^F:
//
//   f_l ~ GP(c_l, k_l),  k_l(x, x') = s_l φ(‖x − x'‖/ℓ_l) + v_l xᵀx'      (l = 1..L latents)
//   y_t = Σ_l W_lt f_l(x) + ε_t,  ε ~ N(0, diag(τ) + U Uᵀ),  τ_t = σ_t² + σ_0²
//
// with φ Matérn 3/2 (default), Matérn 5/2 or RBF, M inducing inputs Z (shared by the latents by
// default, or one set per latent) and a mean-field Gaussian q(u) = Π_l q(u_l), whitened by
// default (q(v_l) = N(m_l, C_l C_lᵀ), u_l = c_l 1 + R_l v_l). All G groups live in one
// GpParameters object: one flat double block per group with the fixed offsets of GpLayout, so
// that training runs the groups in lock-step and an optimiser is a loop over a flat array.
//
// Positivity as in GPyTorch: ℓ = sp(ρ_ℓ), s = sp(ρ_s), v = sp(ρ_v) (or v = sp(ρ_o)·sp(ρ_v) with
// GpConfig::scaled_linear, GPyTorch's ScaleKernel(LinearKernel)), σ_t² = sp(ρ_t) + floor,
// σ_0² = sp(ρ_0) + floor, sp(x) = log(1 + eˣ). U (F x r, unconstrained; r = noise_rank, 0 by
// default) is a low-rank residual correlated over the F steps: what the latents cannot explain
// of one window's future is not independent from step to step (gp-model.md 10).
//
// Usage:
//   GpConfig config;                          // P1 defaults: H = 12, F = 50, L = 3, M = 25
//   GpParameters params(config, 96);          // raw values 0, W = 0, q = prior: see train.h
//   GpWorkspace ws(config, 2048);             // one per thread
//   std::vector<double> grad(params.layout().size);
//   GpEvalStatus st = CalcGroupElbo(config, params.layout(), params.group(g), X_B, Y_B,
//                                   num_data, &ws, grad.data());
//   ApplyNaturalGradientStep(config, params.layout(), 0.4, &ws, params.group(g));
//   GpPredictor predictor(params);            // caches β_l, Ω_l (gp-model.md 3)
//   GpPrediction p(config);
//   predictor.Predict(g, x_star, &p);         // p.mean, p.psi, p.noise_var
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace foresight {

/// The stationary part φ of each latent's kernel.
enum class GpKernel { kMatern32, kMatern52, kRbf };
std::string GpKernelToString(GpKernel kernel);  ///< "matern32", "matern52", "rbf"
/// False (and *kernel untouched) for an unknown name.
bool StringToGpKernel(std::string_view name, GpKernel* kernel);

/// Sizes, kernel and numerical constants of one batched model (gp-model.md 0, 6 and 9).
struct GpConfig {
  int input_size = 12;    ///< H: past values per window
  int output_size = 50;   ///< F: future values per window
  int num_latents = 3;    ///< L
  int num_inducing = 25;  ///< M
  GpKernel kernel = GpKernel::kMatern32;
  bool linear_term = true;      ///< add v·xᵀx' to every latent's kernel
  bool scaled_linear = false;   ///< v = sp(ρ_o)·sp(ρ_v) (GPyTorch's ScaleKernel(Linear))
  bool shared_inducing = true;  ///< one Z for all latents, else one set per latent
  bool whitened = true;         ///< whitened q(v_l), else q(u_l) (unwhitened)
  /// The paper's likelihood τ_t = σ_t² + σ_0² (true), or per-task noise only, τ_t = σ_t²
  /// (false; ρ_0 stays in the layout, unused, gradient 0): gp-model.md 10's configuration point,
  /// since σ_0² on every step over-covers the first steps.
  bool shared_noise = true;
  /// r: columns of the low-rank noise factor U, Cov(ε) = diag(τ) + U Uᵀ; 0 = diagonal noise.
  int noise_rank = 0;
  double jitter_u = 1e-6;     ///< ε_u on diag k(Z, Z) before its Cholesky
  double jitter_f = 1e-6;     ///< ε_f on each latent's prior variance at a data/test input
  double jitter_y = 1e-6;     ///< ε_y on each task's marginal variance
  double noise_floor = 1e-4;  ///< added to sp(ρ_t) and sp(ρ_0)
  double cholesky_retry_jitter = 1e-8;  ///< retry i (1-based) adds this·10^(i−1) to the diagonal
  int cholesky_max_retries = 3;         ///< then the factorisation fails (GPyTorch's max_tries)

  int num_inducing_sets() const { return shared_inducing ? 1 : num_latents; }
  /// False with *error like "GpConfig::num_latents = 0; must be > 0".
  bool IsValid(std::string* error) const;
  /// GPyTorch 1.8.1's float64 constants (1e-3, 1e-4, 1e-8, the float32 floor
  /// 9.999999747378752e-05): what the shared fixtures were computed with.
  void SetGpytorch181Constants();
};

/// Offsets (in doubles) of each parameter inside one group's flat block. Hyperparameters (what
/// Adam updates) are [0, num_hyper); the variational parameters (m, C) follow. Matrices are
/// column-major. Absent parameters (ρ_v without a linear term, ρ_o unless scaled_linear) have
/// offset −1.
struct GpLayout {
  explicit GpLayout(const GpConfig& config);
  std::int64_t z = 0;          ///< (sets) x (H x M): inducing inputs, one column per point
  std::int64_t rho_l = 0;      ///< (L) raw lengthscales
  std::int64_t rho_s = 0;      ///< (L) raw stationary scales
  std::int64_t rho_v = -1;     ///< (L) raw linear variances (v' with scaled_linear)
  std::int64_t rho_o = -1;     ///< (L) raw linear outputscales (scaled_linear only)
  std::int64_t c = 0;          ///< (L) constant means
  std::int64_t w = 0;          ///< (L x F) mixing weights W
  std::int64_t rho_t = 0;      ///< (F) raw task noises
  std::int64_t rho_0 = 0;      ///< (1) raw shared noise
  std::int64_t noise_u = -1;   ///< (F x r) low-rank noise factor U (noise_rank > 0 only)
  std::int64_t m = 0;          ///< (M x L) variational means, column l = m_l
  std::int64_t chol = 0;       ///< (L) x (M x M) lower-triangular C_l (upper part kept 0)
  std::int64_t num_hyper = 0;  ///< = m: the hyperparameter prefix
  std::int64_t size = 0;       ///< doubles per group
};

/// Eigen views of one group's block (const or mutable after Scalar).
template <typename Scalar>
struct GpBlockViewT {
  using Mat = std::conditional_t<std::is_const_v<Scalar>, const Eigen::MatrixXd, Eigen::MatrixXd>;
  using Vec = std::conditional_t<std::is_const_v<Scalar>, const Eigen::VectorXd, Eigen::VectorXd>;
  GpBlockViewT(const GpConfig& config, const GpLayout& layout, Scalar* block)
      : c_(config), l_(layout), p_(block) {}
  /// A mutable view converts to a const one.
  template <typename Other, typename = std::enable_if_t<std::is_const_v<Scalar> &&
                                                        std::is_same_v<const Other, Scalar>>>
  GpBlockViewT(const GpBlockViewT<Other>& other)  // NOLINT(runtime/explicit)
      : c_(other.config()), l_(other.layout()), p_(other.data()) {}
  const GpConfig& config() const { return c_; }
  const GpLayout& layout() const { return l_; }
  Scalar* data() const { return p_; }
  Eigen::Map<Mat> Z(int set) const {  ///< (H x M) inducing inputs of set
    return {p_ + l_.z + std::int64_t{set} * c_.input_size * c_.num_inducing, c_.input_size,
            c_.num_inducing};
  }
  Eigen::Map<Vec> rho_l() const { return {p_ + l_.rho_l, c_.num_latents}; }
  Eigen::Map<Vec> rho_s() const { return {p_ + l_.rho_s, c_.num_latents}; }
  Eigen::Map<Vec> rho_v() const { return {p_ + l_.rho_v, c_.num_latents}; }
  Eigen::Map<Vec> rho_o() const { return {p_ + l_.rho_o, c_.num_latents}; }
  Eigen::Map<Vec> c() const { return {p_ + l_.c, c_.num_latents}; }
  Eigen::Map<Mat> W() const { return {p_ + l_.w, c_.num_latents, c_.output_size}; }
  Eigen::Map<Vec> rho_t() const { return {p_ + l_.rho_t, c_.output_size}; }
  Scalar& rho_0() const { return p_[l_.rho_0]; }
  Eigen::Map<Mat> U() const {  ///< (F x r) low-rank noise factor (r = 0: empty)
    return {p_ + (c_.noise_rank > 0 ? l_.noise_u : 0), c_.output_size, c_.noise_rank};
  }
  Eigen::Map<Mat> m() const { return {p_ + l_.m, c_.num_inducing, c_.num_latents}; }
  Eigen::Map<Mat> C(int l) const {  ///< (M x M) lower-triangular factor of latent l
    return {p_ + l_.chol + std::int64_t{l} * c_.num_inducing * c_.num_inducing, c_.num_inducing,
            c_.num_inducing};
  }
  int set_of(int latent) const { return c_.shared_inducing ? 0 : latent; }

 private:
  const GpConfig& c_;
  const GpLayout& l_;
  Scalar* p_;
};
using GpBlockView = GpBlockViewT<double>;
using GpConstBlockView = GpBlockViewT<const double>;

/// Constrained kernel and noise values of one group (what the formulas use).
struct GpHyper {
  Eigen::VectorXd lengthscale;   ///< (L) ℓ_l
  Eigen::VectorXd scale;         ///< (L) s_l
  Eigen::VectorXd linear;        ///< (L) v_l (0 without a linear term)
  Eigen::VectorXd tau;           ///< (F) τ_t = σ_t² + σ_0²
  Eigen::MatrixXd noise_factor;  ///< (F x r) U
};
GpHyper CalcGpHyper(const GpConfig& config, const GpConstBlockView& view);

/// G groups' parameters, one flat block per group (group g at data().data() + g * layout.size).
/// Constructed with every raw value 0 (GPyTorch's defaults), W = 0, m = 0, C = I; use
/// InitializeGpParameters (train.h) for a training start. Copyable.
class GpParameters {
 public:
  GpParameters(const GpConfig& config, int num_groups);

  const GpConfig& config() const { return config_; }
  const GpLayout& layout() const { return layout_; }
  int num_groups() const { return num_groups_; }
  double* group(int g) { return data_.data() + std::int64_t{g} * layout_.size; }
  const double* group(int g) const { return data_.data() + std::int64_t{g} * layout_.size; }
  GpBlockView view(int g) { return {config_, layout_, group(g)}; }
  GpConstBlockView view(int g) const { return {config_, layout_, group(g)}; }
  /// (G * layout.size) all blocks.
  Eigen::VectorXd& data() { return data_; }
  const Eigen::VectorXd& data() const { return data_; }
  /// Parameters as GPyTorch would count them (stored tensors, full M x M natural matrices).
  std::int64_t CountGpytorchParameters() const;

 private:
  GpConfig config_;
  GpLayout layout_;
  int num_groups_ = 0;
  Eigen::VectorXd data_;
};

/// The same parameters under another noise model: config().shared_noise and noise_rank
/// replaced, every other value copied into the new layout (which differs only by U), U's first
/// min(r, r') columns kept and the others 0. With shared_noise false ρ_0 is kept but unused.
/// @throws std::invalid_argument for a noise rank outside [0, F]
GpParameters WithNoiseModel(const GpParameters& params, bool shared_noise, int noise_rank);

/// Status of one group's evaluation or update. Failures are data, not exceptions (style 2.7).
struct GpEvalStatus {
  bool ok = true;
  int cholesky_retries = 0;  ///< factorisations that needed added jitter
  std::string message;       ///< why it failed, e.g. "latent 1: K_uu is not positive definite..."
};

/// Per-thread buffers and the results of the last CalcGroupElbo, sized once for a config and
/// a maximum batch size (Pinocchio's Data). Fields after the last call, for B = its batch size:
struct GpWorkspace {
  GpWorkspace(const GpConfig& config, int max_batch);
  int max_batch = 0;
  int batch = 0;                            ///< B of the last evaluation
  double elbo = 0.0;                        ///< ℒ̂ = κ Σ ELL_n − Σ KL_l
  double ell = 0.0;                         ///< Σ_{n∈B} ELL_n (no κ)
  Eigen::VectorXd kl;                       ///< (L) KL_l
  Eigen::MatrixXd latent_mean;              ///< (L x max_batch) μ_ln, first B columns valid
  Eigen::MatrixXd latent_var;               ///< (L x max_batch) σ²_ln (includes ε_f)
  Eigen::MatrixXd task_mean;                ///< (F x max_batch) μ_nt
  Eigen::MatrixXd task_var;                 ///< (F x max_batch) v_nt (includes ε_y, not τ)
  Eigen::MatrixXd x;                        ///< (H x max_batch) gather buffer for callers
  Eigen::MatrixXd y;                        ///< (F x max_batch) gather buffer for callers
  std::vector<Eigen::MatrixXd> lambda_hat;  ///< (L) x (M x M) NG target precisions Λ̂_l
  Eigen::MatrixXd h_hat;                    ///< (M x L) NG targets ĥ_l
  std::vector<Eigen::MatrixXd> lambda;      ///< (L) Λ_l after the last NG step
  Eigen::MatrixXd h;                        ///< (M x L) h_l = Λ_l m_l after the last NG step
  // Internal buffers of gp_elbo.cc (per inducing set s, per latent l).
  Eigen::VectorXd x_sqnorm, tau, tmp_b, tmp_m, tmp_m2;
  Eigen::MatrixXd noise_cov, noise_prec, noise_grad;  ///< F x F: Σ, Σ⁻¹, ∂ℒ̂/∂Σ (noise_rank > 0)
  Eigen::MatrixXd w_prec;                             ///< L x F: W Σ⁻¹ (noise_rank > 0)
  Eigen::VectorXd latent_var_sum;                     ///< L: Σ_n σ²_ln
  std::vector<Eigen::VectorXd> z_sqnorm;              ///< (sets) M
  std::vector<Eigen::MatrixXd> cross, r2;             ///< (sets) M x B: ZᵀX, ‖z − x‖²
  std::vector<Eigen::MatrixXd> zz, r2zz;              ///< (sets) M x M
  std::vector<Eigen::MatrixXd> a, phi, chi;  ///< (L) M x B: A (α), φ, sχ/ℓ²
  std::vector<Eigen::MatrixXd> zacc;         ///< (sets) M x B: Z̄ accumulator
  std::vector<Eigen::MatrixXd> chol, rinv, phizz, chizz, q, kinv;  ///< (L) M x M
  Eigen::MatrixXd g_uf;                                            ///< M x B adjoint scratch
  Eigen::MatrixXd s1, s2, s3, s4, s5;                              ///< M x M scratch
  Eigen::MatrixXd mu_bar, resid;                                   ///< F x B
  Eigen::MatrixXd mu_bar_latent;                                   ///< L x B
  Eigen::MatrixXd new_m;                                           ///< M x L (NG step)
  std::vector<Eigen::MatrixXd> new_c;                              ///< (L) M x M (NG step)
  Eigen::VectorXd grad_scratch;                                    ///< layout size
};

/// Computes ℒ̂ for one group on the minibatch (X, Y), its gradient with respect to every raw
/// parameter, and the natural-gradient targets (Λ̂_l, ĥ_l) (gp-model.md 1, 2, 4, 5).
/// @param[in] theta the group's block (layout.size doubles)
/// @param[in] X (H x B) inputs, one column per window; Y (F x B) outputs
/// @param[in] num_data N, so κ = N / B
/// @param[out] grad (layout.size) ∂ℒ̂/∂θ (raw), or nullptr; the upper triangles of C are 0
/// @retval status; on failure ws->elbo is NaN and grad is unspecified
/// @pre B <= ws->max_batch, ws built for config
GpEvalStatus CalcGroupElbo(const GpConfig& config, const GpLayout& layout, const double* theta,
                           const Eigen::Ref<const Eigen::MatrixXd>& X,
                           const Eigen::Ref<const Eigen::MatrixXd>& Y, double num_data,
                           GpWorkspace* ws, double* grad);

/// θ_l ← (1 − γ)θ_l + γθ̂_l for every latent (natural parameters; targets from the last
/// CalcGroupElbo on ws), then (m, C) by the reversal-Cholesky map (gp-model.md 4). theta's
/// (m, C) are written only if every latent succeeds. ws->lambda and ws->h hold the new natural
/// parameters (GPyTorch's natural_mat is −½Λ, natural_vec is h).
GpEvalStatus ApplyNaturalGradientStep(const GpConfig& config, const GpLayout& layout, double gamma,
                                      GpWorkspace* ws, double* theta);

/// (m, C) from natural parameters (h, Λ): JΛJ = L̃L̃ᵀ, U = JL̃J, C = U⁻ᵀ, m = CCᵀh.
/// @retval false if Λ is not positive definite (C, m untouched)
bool NaturalToMeanChol(const Eigen::Ref<const Eigen::VectorXd>& h,
                       const Eigen::Ref<const Eigen::MatrixXd>& Lambda,
                       Eigen::Ref<Eigen::VectorXd> m, Eigen::Ref<Eigen::MatrixXd> C);

/// GPyTorch's psd_safe_cholesky in place on the lower triangle of A (upper part set to 0):
/// fails at once on a non-finite entry, else retries with jitter j·10^i added to the diagonal
/// of the original matrix (i = 0..max_retries−1). Returns the number of retries used, or −1.
int CholeskyWithRetries(Eigen::Ref<Eigen::MatrixXd> A, double retry_jitter, int max_retries);

/// Predictive distribution of one group at one input (gp-model.md 3):
///   E[y*] = mean,  Cov[y*] = psi psiᵀ + noise_factor noise_factorᵀ + diag(noise_var) + jitter_y I,
///   psi = Wᵀ diag(σ*), noise_factor = U.
struct GpPrediction {
  explicit GpPrediction(const GpConfig& config);
  Eigen::VectorXd latent_mean;   ///< (L) μ_l*
  Eigen::VectorXd latent_var;    ///< (L) σ²_l* (includes ε_f, clamped at 0)
  Eigen::VectorXd mean;          ///< (F) E[y*]
  Eigen::MatrixXd psi;           ///< (F x L) low-rank factor of the noise-free covariance
  Eigen::VectorXd noise_var;     ///< (F) τ_t (the likelihood noise's diagonal part)
  Eigen::MatrixXd noise_factor;  ///< (F x r) U (the likelihood noise's low-rank part; r may be 0)
  double jitter_y = 0.0;         ///< ε_y, on the diagonal of both covariances

  Eigen::MatrixXd CovF() const;  ///< (F x F) psi psiᵀ + ε_y I
  Eigen::MatrixXd CovY() const;  ///< (F x F) CovF() + U Uᵀ + diag(noise_var)
  /// log N(y; mean, CovY()) by Woodbury, O(F (L + r)²).
  double LogDensity(const Eigen::Ref<const Eigen::VectorXd>& y) const;
  /// One temporally coherent draw y = mean + psi ξ + U η + sqrt(noise_var + ε_y) ∘ ε
  /// (with_noise) or the noise-free f* = mean + psi ξ (+ sqrt(ε_y) ε). out has size F.
  /// O((L + r) F).
  void Sample(std::mt19937_64* rng, bool with_noise, Eigen::Ref<Eigen::VectorXd> out) const;
  /// One draw with independent steps: mean + sqrt(diag CovY) ∘ ε (the paper's sampler).
  /// Its stream is the same for every noise rank.
  void SampleIndependent(std::mt19937_64* rng, Eigen::Ref<Eigen::VectorXd> out) const;

  Eigen::VectorXd scratch_zx, scratch_r2, scratch_k, scratch_phi, scratch_chi,
      scratch_omega_k;  ///< Predict() scratch (M each)
};

/// Prediction with β_l and Ω_l cached per group and latent (no solves at prediction time).
class GpPredictor {
 public:
  /// @throws std::runtime_error naming the group if a K_uu or S factorisation fails
  explicit GpPredictor(const GpParameters& params);
  const GpConfig& config() const { return config_; }
  int num_groups() const { return num_groups_; }
  /// Fills *out (built for config(); no allocation) for group g at input x (H). Thread-safe
  /// for distinct outputs.
  void Predict(int g, const Eigen::Ref<const Eigen::VectorXd>& x, GpPrediction* out) const;

 private:
  struct Group {
    Eigen::MatrixXd Z;                              ///< (sets x H x M) stacked: H x (sets * M)
    Eigen::VectorXd z_sqnorm;                       ///< (sets * M)
    Eigen::MatrixXd beta;                           ///< (M x L)
    std::vector<Eigen::MatrixXd> omega;             ///< (L) M x M
    Eigen::VectorXd c, lengthscale, scale, linear;  ///< (L)
    Eigen::MatrixXd W;                              ///< (L x F)
    Eigen::VectorXd tau;                            ///< (F)
    Eigen::MatrixXd U;                              ///< (F x r)
  };
  GpConfig config_;
  int num_groups_ = 0;
  std::vector<Group> groups_;
};

namespace internal {
inline double Softplus(double x) { return std::max(x, 0.0) + std::log1p(std::exp(-std::abs(x))); }
inline double Logistic(double x) { return 0.5 * (1.0 + std::tanh(0.5 * x)); }
inline double InverseSoftplus(double y) { return y + std::log(-std::expm1(-y)); }
}  // namespace internal

}  // namespace foresight
