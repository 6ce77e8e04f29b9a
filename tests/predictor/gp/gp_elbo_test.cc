// Tests predictor/src/gp/gp_elbo.cc and gp_predict.cc by independent means: central finite
// differences of every parameter group, the natural-gradient fixed point, Titsias' collapsed
// bound, Cholesky retries, and the predictive covariance and sampler (gp-model.md 8).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/gp.h"

namespace foresight {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

struct Problem {
  GpConfig config;
  MatrixXd X, Y;  // H x N, F x N
  std::vector<int> batch;
  MatrixXd XB, YB;
};

// The spec's verification problem: N = 40, B = 16, H = 4, F = 5, L = 2, M = 6, one inducing
// input placed exactly on a data input of the batch.
Problem MakeProblem(GpConfig config, int N = 40, int B = 16, unsigned seed = 7) {
  Problem p;
  p.config = config;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  const int H = config.input_size, F = config.output_size;
  p.X = MatrixXd::NullaryExpr(H, N, [&] { return n01(rng); });
  p.Y = MatrixXd::NullaryExpr(F, N, [&] { return n01(rng); });
  for (int i = 0; i < B; ++i) p.batch.push_back((i * 5 + 3) % N);
  p.XB.resize(H, B);
  p.YB.resize(F, B);
  for (int j = 0; j < B; ++j) {
    p.XB.col(j) = p.X.col(p.batch[j]);
    p.YB.col(j) = p.Y.col(p.batch[j]);
  }
  return p;
}

GpConfig SmallConfig(bool whitened, bool shared) {
  GpConfig c;
  c.input_size = 4;
  c.output_size = 5;
  c.num_latents = 2;
  c.num_inducing = 6;
  c.whitened = whitened;
  c.shared_inducing = shared;
  return c;
}

GpParameters RandomParameters(const Problem& p, unsigned seed = 11) {
  GpParameters params(p.config, 1);
  GpBlockView v = params.view(0);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  const int M = p.config.num_inducing, L = p.config.num_latents;
  for (int s = 0; s < p.config.num_inducing_sets(); ++s) {
    v.Z(s) = MatrixXd::NullaryExpr(p.config.input_size, M, [&] { return n01(rng); });
  }
  v.Z(0).col(0) = p.XB.col(0);  // r = 0 in K_uf
  for (auto vec : {v.rho_l(), v.rho_s(), v.c()})
    vec = VectorXd::NullaryExpr(L, [&] { return 0.5 * n01(rng); });
  if (p.config.linear_term)
    v.rho_v() = VectorXd::NullaryExpr(L, [&] { return 0.5 * n01(rng) - 1.0; });
  if (p.config.scaled_linear) v.rho_o() = VectorXd::NullaryExpr(L, [&] { return 0.5 * n01(rng); });
  v.W() = MatrixXd::NullaryExpr(L, p.config.output_size, [&] { return n01(rng); });
  v.rho_t() = VectorXd::NullaryExpr(p.config.output_size, [&] { return 0.3 * n01(rng) - 1.0; });
  v.rho_0() = -1.5;
  // Low-rank noise: large enough to correlate the steps, small enough to keep Σ well conditioned.
  v.U() = MatrixXd::NullaryExpr(p.config.output_size, p.config.noise_rank,
                                [&] { return 0.4 * n01(rng); });
  v.m() = MatrixXd::NullaryExpr(M, L, [&] { return 0.5 * n01(rng); });
  for (int l = 0; l < L; ++l) {
    MatrixXd C = MatrixXd::NullaryExpr(M, M, [&] { return 0.2 * n01(rng); });
    C.diagonal() = VectorXd::NullaryExpr(M, [&] { return 0.5 + 0.3 * std::abs(n01(rng)); });
    if (!p.config.whitened) {
      // Unwhitened q(u) lives on the scale of K: start near the prior's factor.
      C *= 0.7;
    }
    v.C(l) = C.triangularView<Eigen::Lower>();
  }
  return params;
}

double Elbo(const Problem& p, const GpParameters& params, GpWorkspace* ws) {
  const GpEvalStatus st = CalcGroupElbo(p.config, params.layout(), params.group(0), p.XB, p.YB,
                                        p.X.cols(), ws, nullptr);
  EXPECT_TRUE(st.ok) << st.message;
  return ws->elbo;
}

struct Range {
  std::string name;
  std::int64_t begin, count;
  bool lower_triangles = false;  // C blocks: only the lower triangle is a parameter
};

std::vector<Range> Groups(const GpConfig& c, const GpLayout& l) {
  const std::int64_t L = c.num_latents, M = c.num_inducing;
  std::vector<Range> r = {{"Z", l.z, l.rho_l - l.z},     {"rho_l", l.rho_l, L},
                          {"rho_s", l.rho_s, L},         {"c", l.c, L},
                          {"W", l.w, L * c.output_size}, {"rho_t", l.rho_t, c.output_size},
                          {"rho_0", l.rho_0, 1},         {"m", l.m, M * L},
                          {"C", l.chol, L * M * M, true}};
  if (l.rho_v >= 0) r.push_back({"rho_v", l.rho_v, L});
  if (l.rho_o >= 0) r.push_back({"rho_o", l.rho_o, L});
  if (l.noise_u >= 0) r.push_back({"U", l.noise_u, c.output_size * c.noise_rank});
  // Without the shared noise rho_0 is unused (checked separately).
  if (!c.shared_noise) std::erase_if(r, [](const Range& x) { return x.name == "rho_0"; });
  return r;
}

// max|analytic − FD| / max|FD| for each parameter group.
void CheckGradients(const GpConfig& config, double tolerance) {
  const Problem p = MakeProblem(config);
  GpParameters params = RandomParameters(p);
  const GpLayout& layout = params.layout();
  GpWorkspace ws(config, 16);
  std::vector<double> grad(layout.size);
  ASSERT_TRUE(
      CalcGroupElbo(config, layout, params.group(0), p.XB, p.YB, p.X.cols(), &ws, grad.data()).ok);
  const double h = 1e-5;
  const std::int64_t M = config.num_inducing;
  for (const Range& r : Groups(config, layout)) {
    double max_diff = 0, max_fd = 0;
    for (std::int64_t i = r.begin; i < r.begin + r.count; ++i) {
      if (r.lower_triangles) {
        const std::int64_t k = (i - r.begin) % (M * M), row = k % M, col = k / M;
        if (row < col) {
          EXPECT_EQ(grad[i], 0.0) << "upper triangle of C";
          continue;
        }
      }
      double* x = params.group(0) + i;
      const double x0 = *x;
      *x = x0 + h;
      const double up = Elbo(p, params, &ws);
      *x = x0 - h;
      const double down = Elbo(p, params, &ws);
      *x = x0;
      const double fd = (up - down) / (2 * h);
      max_diff = std::max(max_diff, std::abs(grad[i] - fd));
      max_fd = std::max(max_fd, std::abs(fd));
    }
    ASSERT_GT(max_fd, 0.0) << r.name;
    EXPECT_LT(max_diff / max_fd, tolerance)
        << r.name << ": max diff " << max_diff << ", max |FD| " << max_fd;
  }
}

constexpr double kFdTolerance = 1e-6;  // relative; the spec observed <= 4e-9 with h = 1e-5

TEST(GpElboGradient, WhitenedSharedZ) { CheckGradients(SmallConfig(true, true), kFdTolerance); }
TEST(GpElboGradient, WhitenedPerLatentZ) { CheckGradients(SmallConfig(true, false), kFdTolerance); }
TEST(GpElboGradient, UnwhitenedSharedZ) { CheckGradients(SmallConfig(false, true), kFdTolerance); }
TEST(GpElboGradient, UnwhitenedPerLatentZ) {
  CheckGradients(SmallConfig(false, false), kFdTolerance);
}
TEST(GpElboGradient, PerTaskNoiseOnly) {
  GpConfig config = SmallConfig(true, true);
  config.shared_noise = false;
  CheckGradients(config, kFdTolerance);
  // rho_0 neither enters the ELBO nor gets a gradient; tau is sp(rho_t) + floor alone.
  const Problem p = MakeProblem(config);
  GpParameters params = RandomParameters(p);
  GpWorkspace ws(config, 16);
  std::vector<double> grad(params.layout().size);
  ASSERT_TRUE(CalcGroupElbo(config, params.layout(), params.group(0), p.XB, p.YB, p.X.cols(), &ws,
                            grad.data())
                  .ok);
  EXPECT_EQ(grad[params.layout().rho_0], 0.0);
  const double elbo = ws.elbo;
  params.view(0).rho_0() = 3.0;
  EXPECT_EQ(Elbo(p, params, &ws), elbo);
  const GpHyper hp = CalcGpHyper(config, params.view(0));
  EXPECT_EQ(hp.tau(2), internal::Softplus(params.view(0).rho_t()(2)) + config.noise_floor);
  config.shared_noise = true;
  EXPECT_GT(CalcGpHyper(config, params.view(0)).tau(2), hp.tau(2) + 1.0);
}

GpConfig LowRankConfig(bool whitened, bool shared_noise, int rank = 2) {
  GpConfig c = SmallConfig(whitened, true);
  c.shared_noise = shared_noise;
  c.noise_rank = rank;
  return c;
}

TEST(GpElboGradient, LowRankNoise) {
  for (bool whitened : {true, false}) {
    for (bool shared : {false, true}) {
      SCOPED_TRACE(std::string(whitened ? "whitened" : "unwhitened") + (shared ? ", shared" : ""));
      CheckGradients(LowRankConfig(whitened, shared), kFdTolerance);
    }
  }
  CheckGradients(LowRankConfig(true, false, 5), kFdTolerance);  // full rank, r = F
}

// The low-rank ELL against a dense evaluation of the same expectation, per window,
//   E_q log N(y_n; Wᵀf_n, Σ) = log N(y_n; Wᵀμ_n, Σ) − ½ tr(Σ⁻¹ (Wᵀ diag(σ²_n) W + ε_y I)),
// with Σ = diag(τ) + UUᵀ built here; and with U = 0 the diagonal model exactly.
TEST(GpElbo, LowRankNoiseIsTheDenseExpectation) {
  for (bool whitened : {true, false}) {
    const GpConfig config = LowRankConfig(whitened, false);
    const Problem p = MakeProblem(config);
    GpParameters params = RandomParameters(p);
    GpWorkspace ws(config, 16);
    Elbo(p, params, &ws);
    const GpConstBlockView v = params.view(0);
    const GpHyper hp = CalcGpHyper(config, v);
    const MatrixXd U = v.U();
    MatrixXd Sigma = U * U.transpose();
    Sigma.diagonal() += hp.tau;
    Eigen::LLT<MatrixXd> llt(Sigma);
    const MatrixXd W = v.W();
    const int F = config.output_size;
    const double log_det = 2 * MatrixXd(llt.matrixL()).diagonal().array().log().sum();
    double ell = 0;
    for (int n = 0; n < p.XB.cols(); ++n) {
      const VectorXd r = p.YB.col(n) - W.transpose() * ws.latent_mean.col(n);
      MatrixXd cov_f = W.transpose() * ws.latent_var.col(n).asDiagonal() * W;
      cov_f.diagonal().array() += config.jitter_y;
      ell += -0.5 *
             (F * std::log(2 * M_PI) + log_det + r.dot(llt.solve(r)) + llt.solve(cov_f).trace());
    }
    EXPECT_NEAR(ws.ell, ell, 1e-10 * std::abs(ell));
    // The correlated noise is a different model: its ELL differs from the diagonal one's.
    const GpParameters diag_params = WithNoiseModel(params, config.shared_noise, 0);
    const GpConfig& diagonal = diag_params.config();
    GpWorkspace dws(diagonal, 16);
    const Problem dp = MakeProblem(diagonal);
    const double diag_elbo = Elbo(dp, diag_params, &dws);
    EXPECT_GT(std::abs(dws.ell - ws.ell), 1e-3 * std::abs(ell));
    params.view(0).U().setZero();
    EXPECT_NEAR(Elbo(p, params, &ws), diag_elbo, 1e-12 * std::abs(diag_elbo));
  }
}

// Another noise model keeps every other parameter: there and back is the identity, U's common
// columns survive a change of rank, new ones start at 0.
TEST(GpParameters, WithNoiseModelKeepsEverythingButTheNoise) {
  const Problem p = MakeProblem(LowRankConfig(true, false, 2));
  const GpParameters params = RandomParameters(p);
  const GpParameters wider = WithNoiseModel(params, true, 3);
  EXPECT_TRUE(wider.config().shared_noise);
  EXPECT_EQ(MatrixXd(wider.view(0).U().leftCols(2)), MatrixXd(params.view(0).U()));
  EXPECT_EQ(VectorXd(wider.view(0).U().col(2)), VectorXd::Zero(5));
  EXPECT_EQ(wider.view(0).rho_0(), params.view(0).rho_0());
  EXPECT_EQ(MatrixXd(wider.view(0).C(1)), MatrixXd(params.view(0).C(1)));
  const GpParameters back = WithNoiseModel(wider, false, 2);
  EXPECT_EQ(back.data(), params.data());
  EXPECT_THROW(WithNoiseModel(params, false, 6), std::invalid_argument);
}

TEST(GpElboGradient, KernelsAndLinearForms) {
  for (GpKernel k : {GpKernel::kMatern32, GpKernel::kMatern52, GpKernel::kRbf}) {
    for (int form = 0; form < 3; ++form) {
      GpConfig c = SmallConfig(true, true);
      c.kernel = k;
      c.linear_term = form != 0;
      c.scaled_linear = form == 2;
      SCOPED_TRACE(GpKernelToString(k) + " linear form " + std::to_string(form));
      CheckGradients(c, kFdTolerance);
    }
  }
  GpConfig c = SmallConfig(false, false);
  c.kernel = GpKernel::kMatern52;
  c.scaled_linear = true;
  CheckGradients(c, kFdTolerance);
}

// Natural-gradient targets equal ∂ℒ̂/∂η (gp-model.md 4): with θ = (h, −½Λ) and η = (m, S + mmᵀ),
// θ̂ − θ is the gradient in η. Check through the (m, C) gradient: ∂ℒ/∂m = g_η1 + 2 g_η2 m and
// ∂ℒ/∂C = tril(2 g_η2 C), g_η1 = ĥ − h, g_η2 = −½(Λ̂ − Λ).
void CheckNaturalTargets(bool whitened, int noise_rank = 0) {
  GpConfig config = SmallConfig(whitened, true);
  config.noise_rank = noise_rank;
  const Problem p = MakeProblem(config);
  GpParameters params = RandomParameters(p);
  GpWorkspace ws(config, 16);
  std::vector<double> grad(params.layout().size);
  ASSERT_TRUE(CalcGroupElbo(config, params.layout(), params.group(0), p.XB, p.YB, p.X.cols(), &ws,
                            grad.data())
                  .ok);
  const GpConstBlockView v = params.view(0);
  const GpConstBlockView gv(config, params.layout(), grad.data());
  for (int l = 0; l < config.num_latents; ++l) {
    const MatrixXd C = v.C(l);
    const MatrixXd Cinv = C.triangularView<Eigen::Lower>().solve(MatrixXd::Identity(6, 6));
    const MatrixXd Lambda = Cinv.transpose() * Cinv;
    const VectorXd m = v.m().col(l);
    const VectorXd g1 = ws.h_hat.col(l) - Lambda * m;
    const MatrixXd g2 = -0.5 * (ws.lambda_hat[l] - Lambda);
    const VectorXd dm = g1 + 2 * g2 * m;
    const MatrixXd dC = (2 * g2 * C).triangularView<Eigen::Lower>();
    EXPECT_TRUE(testing::CompareMatricesRelative(dm, gv.m().col(l), 1e-10)) << l;
    EXPECT_TRUE(testing::CompareMatricesRelative(dC, gv.C(l), 1e-10)) << l;
  }
}
TEST(GpNaturalGradient, TargetsAreExpectationGradientsWhitened) { CheckNaturalTargets(true); }
TEST(GpNaturalGradient, TargetsAreExpectationGradientsUnwhitened) { CheckNaturalTargets(false); }
TEST(GpNaturalGradient, TargetsAreExpectationGradientsWithLowRankNoise) {
  CheckNaturalTargets(true, 2);
  CheckNaturalTargets(false, 2);
}

// L = 1, full batch: one γ = 1 step reaches the optimum of q.
void CheckFixedPoint(bool whitened, int noise_rank = 0) {
  GpConfig config = SmallConfig(whitened, true);
  config.num_latents = 1;
  config.noise_rank = noise_rank;
  Problem p = MakeProblem(config, 40, 40);
  GpParameters params = RandomParameters(p);
  GpWorkspace ws(config, 40);
  const GpLayout& layout = params.layout();
  std::vector<double> grad(layout.size);
  auto q_grad_norm = [&] {
    EXPECT_TRUE(
        CalcGroupElbo(config, layout, params.group(0), p.XB, p.YB, 40, &ws, grad.data()).ok);
    return Eigen::Map<VectorXd>(grad.data() + layout.m, layout.size - layout.m)
        .cwiseAbs()
        .maxCoeff();
  };
  const double before = q_grad_norm();
  ASSERT_TRUE(ApplyNaturalGradientStep(config, layout, 1.0, &ws, params.group(0)).ok);
  const double after = q_grad_norm();
  EXPECT_GT(before, 1.0);
  EXPECT_LT(after, 1e-9 * before) << before << " -> " << after;
  const double elbo = ws.elbo;
  ASSERT_TRUE(ApplyNaturalGradientStep(config, layout, 0.4, &ws, params.group(0)).ok);
  EXPECT_NEAR(Elbo(p, params, &ws), elbo, 1e-10 * std::abs(elbo));
  // Random perturbations of (m, C) lower the ELBO.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01;
  const GpParameters best = params;
  for (int k = 0; k < 20; ++k) {
    params = best;
    for (std::int64_t i = layout.m; i < layout.size; ++i) params.group(0)[i] += 1e-3 * n01(rng);
    for (int l = 0; l < 1; ++l) {
      Eigen::Map<MatrixXd> C = params.view(0).C(l);
      C.triangularView<Eigen::StrictlyUpper>().setZero();
    }
    EXPECT_LT(Elbo(p, params, &ws), elbo) << k;
  }
}
TEST(GpNaturalGradient, FullBatchStepReachesOptimumWhitened) { CheckFixedPoint(true); }
TEST(GpNaturalGradient, FullBatchStepReachesOptimumUnwhitened) { CheckFixedPoint(false); }
// With correlated noise the likelihood is still conjugate: one γ = 1 step is still optimal.
TEST(GpNaturalGradient, FullBatchStepReachesOptimumWithLowRankNoise) {
  CheckFixedPoint(true, 2);
  CheckFixedPoint(false, 2);
}

// Independent Matérn 3/2 + linear kernel matrix (dense, direct distances).
MatrixXd KernelMatrix(const MatrixXd& A, const MatrixXd& B, double ell, double s, double v) {
  MatrixXd K(A.cols(), B.cols());
  for (int i = 0; i < A.cols(); ++i) {
    for (int j = 0; j < B.cols(); ++j) {
      const double r = (A.col(i) - B.col(j)).norm();
      K(i, j) = s * (1 + std::sqrt(3.0) * r / ell) * std::exp(-std::sqrt(3.0) * r / ell) +
                v * A.col(i).dot(B.col(j));
    }
  }
  return K;
}

// F = 1, L = 1, full batch: after one γ = 1 step the ELBO equals Titsias' collapsed bound
// log N(y; W c 1, W² Q_ff + τ I) − W² tr(K_ff − Q_ff) / (2τ).
void CheckTitsias(bool whitened) {
  GpConfig config = SmallConfig(whitened, true);
  config.num_latents = 1;
  config.output_size = 1;
  config.jitter_y = 0.0;
  Problem p = MakeProblem(config, 30, 30);
  GpParameters params = RandomParameters(p);
  GpWorkspace ws(config, 30);
  const GpLayout& layout = params.layout();
  ASSERT_TRUE(CalcGroupElbo(config, layout, params.group(0), p.XB, p.YB, 30, &ws, nullptr).ok);
  ASSERT_TRUE(ApplyNaturalGradientStep(config, layout, 1.0, &ws, params.group(0)).ok);
  const double elbo = Elbo(p, params, &ws);
  const GpConstBlockView v = params.view(0);
  const GpHyper hp = CalcGpHyper(config, v);
  const MatrixXd Z = v.Z(0);
  MatrixXd Kuu = KernelMatrix(Z, Z, hp.lengthscale(0), hp.scale(0), hp.linear(0));
  Kuu.diagonal().array() += config.jitter_u;
  const MatrixXd Kuf = KernelMatrix(Z, p.XB, hp.lengthscale(0), hp.scale(0), hp.linear(0));
  const MatrixXd Qff = Kuf.transpose() * Kuu.llt().solve(Kuf);
  const double w = v.W()(0, 0), tau = hp.tau(0);
  const int N = 30;
  MatrixXd Sigma = w * w * Qff;
  Sigma.diagonal().array() += tau;
  const VectorXd r = p.YB.row(0).transpose().array() - w * v.c()(0);
  Eigen::LLT<MatrixXd> llt(Sigma);
  const double log_det = 2 * MatrixXd(llt.matrixL()).diagonal().array().log().sum();
  double trace = 0;
  for (int n = 0; n < N; ++n) {
    trace += hp.scale(0) + hp.linear(0) * p.XB.col(n).squaredNorm() + config.jitter_f - Qff(n, n);
  }
  const double bound =
      -0.5 * (N * std::log(2 * M_PI) + log_det + r.dot(llt.solve(r))) - w * w * trace / (2 * tau);
  EXPECT_NEAR(elbo, bound, 1e-10 * std::abs(bound));
}
TEST(GpNaturalGradient, TitsiasBoundWhitened) { CheckTitsias(true); }
TEST(GpNaturalGradient, TitsiasBoundUnwhitened) { CheckTitsias(false); }

TEST(GpCholesky, RetriesThenFailsClearly) {
  MatrixXd A = MatrixXd::Identity(3, 3);
  A(2, 2) = -5e-9;  // needs the first retry jitter (1e-8)
  EXPECT_EQ(CholeskyWithRetries(A, 1e-8, 3), 1);
  A = MatrixXd::Identity(3, 3);
  A(1, 1) = -1.0;
  EXPECT_EQ(CholeskyWithRetries(A, 1e-8, 3), -1);
  A = MatrixXd::Identity(3, 3);
  A(0, 1) = A(1, 0) = std::nan("");
  EXPECT_EQ(CholeskyWithRetries(A, 1e-8, 3), -1);
  A = MatrixXd::Identity(3, 3);
  EXPECT_EQ(CholeskyWithRetries(A, 1e-8, 3), 0);
}

TEST(GpCholesky, NonFiniteInducingInputFailsWithMessage) {
  const GpConfig config = SmallConfig(true, true);
  const Problem p = MakeProblem(config);
  GpParameters params = RandomParameters(p);
  params.view(0).Z(0)(1, 2) = std::nan("");
  const VectorXd before = params.data();
  GpWorkspace ws(config, 16);
  const GpEvalStatus st =
      CalcGroupElbo(config, params.layout(), params.group(0), p.XB, p.YB, 40, &ws, nullptr);
  EXPECT_FALSE(st.ok);
  EXPECT_NE(st.message.find("K_uu"), std::string::npos) << st.message;
  EXPECT_TRUE(std::isnan(ws.elbo));
  // A failed evaluation leaves the parameters as they were (bit for bit, the NaN included).
  ASSERT_EQ(params.data().size(), before.size());
  EXPECT_EQ(std::memcmp(params.data().data(), before.data(), sizeof(double) * before.size()), 0);
}

// theta's (m, C) are written only if every latent's update succeeds: a step that fails at the
// last latent leaves the first latent's (m, C) unchanged too.
TEST(GpNaturalGradient, FailedStepLeavesTheParameters) {
  const GpConfig config = SmallConfig(true, true);
  const Problem p = MakeProblem(config);
  GpParameters params = RandomParameters(p);
  const GpLayout& layout = params.layout();
  GpWorkspace ws(config, 16);
  ASSERT_TRUE(CalcGroupElbo(config, layout, params.group(0), p.XB, p.YB, 40, &ws, nullptr).ok);
  const VectorXd before = params.data();
  // The control: the same step without the fault moves latent 0's mean.
  {
    GpParameters moved = params;
    GpWorkspace ws_copy = ws;
    ASSERT_TRUE(ApplyNaturalGradientStep(config, layout, 1.0, &ws_copy, moved.group(0)).ok);
    EXPECT_GT((moved.view(0).m().col(0) - params.view(0).m().col(0)).cwiseAbs().maxCoeff(), 1e-6);
  }
  ws.lambda_hat[1] = -MatrixXd::Identity(config.num_inducing, config.num_inducing);
  const GpEvalStatus st = ApplyNaturalGradientStep(config, layout, 1.0, &ws, params.group(0));
  EXPECT_FALSE(st.ok);
  EXPECT_NE(st.message.find("latent 1"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("not positive definite"), std::string::npos) << st.message;
  EXPECT_EQ(std::memcmp(params.data().data(), before.data(), sizeof(double) * before.size()), 0);
}

TEST(GpCholesky, IndefiniteKernelMatrixTakesRetryPathAndFails) {
  // Two coincident inducing inputs and no jitter: K_uu is singular. Rounding makes it
  // (numerically) indefinite or semi-definite; the retries add 1e-8, 1e-7 and 1e-6 and succeed,
  // and with zero retries allowed it fails.
  GpConfig config = SmallConfig(true, true);
  config.jitter_u = 0.0;
  config.linear_term = false;
  const Problem p = MakeProblem(config);
  GpParameters params = RandomParameters(p);
  params.view(0).Z(0).col(1) = params.view(0).Z(0).col(2);
  GpWorkspace ws(config, 16);
  GpEvalStatus st =
      CalcGroupElbo(config, params.layout(), params.group(0), p.XB, p.YB, 40, &ws, nullptr);
  ASSERT_TRUE(st.ok) << st.message;
  EXPECT_GT(st.cholesky_retries, 0);
  config.cholesky_max_retries = 0;
  st = CalcGroupElbo(config, params.layout(), params.group(0), p.XB, p.YB, 40, &ws, nullptr);
  EXPECT_FALSE(st.ok);
  EXPECT_NE(st.message.find("not positive definite"), std::string::npos) << st.message;
}

TEST(GpPrediction, CovarianceIsSymmetricPositiveDefiniteAndDensityMatches) {
  for (int rank : {0, 2}) {
    for (bool whitened : {true, false}) {
      GpConfig config = SmallConfig(whitened, false);
      config.noise_rank = rank;
      const Problem p = MakeProblem(config);
      GpParameters params = RandomParameters(p);
      GpPredictor predictor(params);
      GpPrediction pred(config);
      predictor.Predict(0, p.X.col(5), &pred);
      const MatrixXd cov = pred.CovY();
      EXPECT_EQ((cov - cov.transpose()).cwiseAbs().maxCoeff(), 0.0);
      Eigen::SelfAdjointEigenSolver<MatrixXd> eig(cov);
      EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
      const VectorXd y = p.Y.col(5);
      Eigen::LLT<MatrixXd> llt(cov);
      const VectorXd r = y - pred.mean;
      const double dense =
          -0.5 * (5 * std::log(2 * M_PI) +
                  2 * MatrixXd(llt.matrixL()).diagonal().array().log().sum() + r.dot(llt.solve(r)));
      EXPECT_NEAR(pred.LogDensity(y), dense, 1e-12 * std::abs(dense));
      // The noise part of the covariance is diag(τ) + UUᵀ, independently built.
      const GpHyper hp = CalcGpHyper(config, params.view(0));
      MatrixXd noise = hp.noise_factor * hp.noise_factor.transpose();
      noise.diagonal() += hp.tau;
      EXPECT_TRUE(testing::CompareMatricesRelative(cov - pred.CovF(), noise, 1e-12));
      EXPECT_EQ(pred.noise_factor.cols(), rank);
    }
  }
}

TEST(GpPrediction, SamplerMatchesAnalyticMoments) {
  for (int rank : {0, 2}) {
    SCOPED_TRACE("noise rank " + std::to_string(rank));
    GpConfig config = SmallConfig(true, true);
    config.noise_rank = rank;
    const Problem p = MakeProblem(config);
    GpParameters params = RandomParameters(p);
    GpPredictor predictor(params);
    GpPrediction pred(config);
    predictor.Predict(0, p.X.col(3), &pred);
    std::mt19937_64 rng(42);
    const int n = 200000;
    // Sample mean and covariance of n draws of `draw`.
    auto moments = [&](auto draw) {
      VectorXd y(5), sum = VectorXd::Zero(5);
      MatrixXd sum2 = MatrixXd::Zero(5, 5);
      for (int k = 0; k < n; ++k) {
        draw(y);
        sum += y;
        sum2 += y * y.transpose();
      }
      const VectorXd mean = sum / n;
      return std::pair<VectorXd, MatrixXd>(mean, sum2 / n - mean * mean.transpose());
    };
    const auto [mean, cov] = moments([&](VectorXd& y) { pred.Sample(&rng, true, y); });
    const MatrixXd ref = pred.CovY();
    const double scale = ref.diagonal().maxCoeff();
    // Monte Carlo standard error of a covariance entry ~ scale * sqrt(2 / n) ≈ 3e-3 scale.
    EXPECT_LT((mean - pred.mean).cwiseAbs().maxCoeff(), 5 * std::sqrt(scale / n));
    EXPECT_LT((cov - ref).cwiseAbs().maxCoeff(), 0.015 * scale);
    // Independent sampler: diagonal right, off-diagonal ~0.
    const MatrixXd cov_i = moments([&](VectorXd& y) { pred.SampleIndependent(&rng, y); }).second;
    EXPECT_LT((cov_i.diagonal() - ref.diagonal()).cwiseAbs().maxCoeff(), 0.015 * scale);
    MatrixXd off = cov_i;
    off.diagonal().setZero();
    EXPECT_LT(off.cwiseAbs().maxCoeff(), 0.015 * scale);
    if (rank > 0) {
      // The low-rank noise correlates the steps far beyond the Monte Carlo error.
      MatrixXd ref_off = ref;
      ref_off.diagonal().setZero();
      EXPECT_GT(ref_off.cwiseAbs().maxCoeff(), 0.1 * scale);
    }
  }
}

TEST(GpConfig, IsValidNamesTheField) {
  GpConfig c;
  std::string error;
  EXPECT_TRUE(c.IsValid(&error));
  c.num_latents = 0;
  EXPECT_FALSE(c.IsValid(&error));
  EXPECT_EQ(error, "GpConfig::num_latents = 0; must be > 0");
  c.num_latents = 3;
  c.noise_rank = 51;
  EXPECT_FALSE(c.IsValid(&error));
  EXPECT_EQ(error, "GpConfig::noise_rank = 51; must be in [0, output_size]");
  c.noise_rank = -1;
  EXPECT_FALSE(c.IsValid(&error));
  GpKernel k;
  EXPECT_TRUE(StringToGpKernel("rbf", &k));
  EXPECT_EQ(k, GpKernel::kRbf);
  EXPECT_FALSE(StringToGpKernel("cosine", &k));
}

TEST(GpParameters, GpytorchParameterCountOfP1Default) {
  GpParameters params(GpConfig{}, 96);
  EXPECT_EQ(params.CountGpytorchParameters(), 2463 * 96);  // gp-model.md 9
  GpConfig low_rank;
  low_rank.noise_rank = 3;
  EXPECT_EQ(GpParameters(low_rank, 96).CountGpytorchParameters(), (2463 + 50 * 3) * 96);
}

}  // namespace
}  // namespace foresight
