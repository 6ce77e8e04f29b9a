// Tests predictor/src/gp/train.cc and kmeans.cc: training on series drawn from a known
// Gaussian process (a stable AR(2) process per group), determinism, thread independence, the
// failure path, K-means and the options' checks.
#include "foresight/predictor/train.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/gp.h"

namespace foresight {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr int kH = 6, kF = 5, kT = 3000, kSplit = 2200;

// Each group's series is a stationary AR(2) process, i.e. a Gaussian process in time with a
// damped-oscillator covariance, with its own frequency; normalised to unit variance.
struct Synthetic {
  GpTrainingData data;
  std::vector<std::int64_t> train, val;
  std::vector<double> a1, a2, noise_sd;  // per group: the AR(2) coefficients, the innovations' sd
                                         // in normalised units
};

Synthetic MakeSynthetic(int groups) {
  Synthetic s;
  s.data.input_size = kH;
  s.data.output_size = kF;
  s.data.series.resize(groups, kT);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01;
  for (int g = 0; g < groups; ++g) {
    const double r = 0.95, w = 0.15 + 0.1 * g;
    const double a1 = 2 * r * std::cos(w), a2 = -r * r;
    double x1 = 0, x2 = 0;
    VectorXd x(kT);
    for (int t = -200; t < kT; ++t) {
      const double x0 = a1 * x1 + a2 * x2 + 0.3 * n01(rng);
      x2 = x1;
      x1 = x0;
      if (t >= 0) x(t) = x0;
    }
    const double sd = std::sqrt((x.array() - x.mean()).square().mean());
    x = (x.array() - x.mean()) / sd;
    s.data.series.row(g) = x.cast<float>().transpose();
    s.a1.push_back(a1);
    s.a2.push_back(a2);
    s.noise_sd.push_back(0.3 / sd);
  }
  for (std::int64_t t = 0; t + kH + kF <= kSplit; ++t) s.train.push_back(t);
  for (std::int64_t t = kSplit + 50; t + kH + kF <= kT; t += 3) s.val.push_back(t);
  return s;
}

GpConfig SmallConfig() {
  GpConfig c;
  c.input_size = kH;
  c.output_size = kF;
  c.num_latents = 2;
  c.num_inducing = 10;
  return c;
}

TrainOptions SmallOptions() {
  TrainOptions o;
  o.minibatch_size = 64;  // many small steps: Adam needs a few hundred to move the noise
  o.max_epochs = 12;
  o.warmup_epochs = 1;
  o.kmeans_sample_size = 1000;
  o.seed = 3;
  return o;
}

// Training-split windows only, as GpTrainingData whose window_starts are `windows`.
GpTrainingData Subset(const GpTrainingData& data, const std::vector<std::int64_t>& windows) {
  GpTrainingData d = data;
  d.window_starts = windows;
  return d;
}

// Zero velocity: ŷ_t = x_H (last observed value), with a per-step Gaussian variance fitted on
// the training windows; mean NLL per value on the validation windows.
double ZeroVelocityNll(const Synthetic& s, int groups) {
  double total = 0;
  for (int g = 0; g < groups; ++g) {
    const auto row = s.data.series.row(g).cast<double>();
    VectorXd var = VectorXd::Zero(kF);
    for (std::int64_t w : s.train) {
      for (int t = 0; t < kF; ++t) var(t) += std::pow(row(w + kH + t) - row(w + kH - 1), 2);
    }
    var /= static_cast<double>(s.train.size());
    for (std::int64_t w : s.val) {
      for (int t = 0; t < kF; ++t) {
        const double e = row(w + kH + t) - row(w + kH - 1);
        total += 0.5 * (std::log(2 * M_PI * var(t)) + e * e / var(t));
      }
    }
  }
  return total / (groups * static_cast<double>(s.val.size()) * kF);
}

TEST(Train, BeatsPriorAndZeroVelocityOnKnownGp) {
  const int G = 2;
  const Synthetic s = MakeSynthetic(G);
  const GpTrainingData train = Subset(s.data, s.train);
  const GpTrainingData val = Subset(s.data, s.val);
  GpParameters params(SmallConfig(), G);
  TrainOptions options = SmallOptions();
  InitializeGpParameters(options, train, &params);
  const double prior_nll = CalcMeanNll(params, val);
  std::vector<EpochReport> reports;
  options.progress = [&](const EpochReport& r) {
    reports.push_back(r);
    if (std::getenv("GP_VERBOSE")) std::printf("%s\n", r.BriefReport().c_str());
  };
  options.validation_nll = [&](const GpParameters& p) { return CalcMeanNll(p, val); };
  const TrainSummary summary = Train(options, train, &params);
  ASSERT_NE(summary.status, TrainStatus::kFailed) << summary.message;
  EXPECT_EQ(summary.num_skipped_updates, 0);
  ASSERT_EQ(static_cast<int>(reports.size()), summary.epochs);
  EXPECT_EQ(reports.front().epoch, 1);
  EXPECT_GT(reports.back().elbo_per_datum, reports.front().elbo_per_datum);
  const double nll = CalcMeanNll(params, val);
  EXPECT_EQ(nll, summary.best_val_nll);  // the best epoch's parameters are kept
  const double zv_nll = ZeroVelocityNll(s, G);
  EXPECT_LT(nll, prior_nll - 0.3) << "prior " << prior_nll;
  EXPECT_LT(nll, zv_nll - 0.3) << "zero velocity " << zv_nll;
  EXPECT_FALSE(summary.BriefReport().empty());
}

// The exact predictive NLL per value of the AR(2) processes' futures given their pasts: the
// F-step forecast errors are e_k = Σ_{j<k} h_j ε_{k−j} (h the impulse response), so
// Cov(e) = σ² A Aᵀ with A_kj = h_{k−j}, whatever the past.
double TrueFutureNll(const Synthetic& s, int groups) {
  double total = 0;
  for (int g = 0; g < groups; ++g) {
    VectorXd h(kF);
    for (int j = 0; j < kF; ++j) {
      h(j) = j == 0 ? 1.0 : s.a1[g] * h(j - 1) + (j >= 2 ? s.a2[g] * h(j - 2) : 0.0);
    }
    MatrixXd A = MatrixXd::Zero(kF, kF);
    for (int k = 0; k < kF; ++k) {
      for (int j = 0; j <= k; ++j) A(k, j) = h(k - j);
    }
    const MatrixXd cov = s.noise_sd[g] * s.noise_sd[g] * A * A.transpose();
    const double log_det = 2 * MatrixXd(cov.llt().matrixL()).diagonal().array().log().sum();
    total += 0.5 * (kF * std::log(2 * M_PI) + log_det + kF) / kF;
  }
  return total / groups;
}

// The low-rank noise fitted to a body trained with per-step noise (--noise low_rank): the AR(2)
// futures are strongly correlated over the steps, which per-step noise cannot say. The fit
// lowers the held-out joint NLL toward the true process's (not below it), keeps every parameter
// but the noise, and at full rank is the ELBO's maximiser in (τ, U): Σ is the residual
// covariance S / N of the training windows, computed here with GpPredictor, and the full-batch
// gradient there vanishes.
TEST(FitLowRankNoise, LearnsTheCorrelatedFutureOfAKnownProcess) {
  const int G = 2;
  const Synthetic s = MakeSynthetic(G);
  const GpTrainingData train = Subset(s.data, s.train);
  const GpTrainingData val = Subset(s.data, s.val);
  GpConfig config = SmallConfig();
  config.shared_noise = false;
  GpParameters params(config, G);
  TrainOptions options = SmallOptions();
  InitializeGpParameters(options, train, &params);
  ASSERT_NE(Train(options, train, &params).status, TrainStatus::kFailed);
  const double diagonal_nll = CalcMeanNll(params, val);
  const double true_nll = TrueFutureNll(s, G);
  const GpParameters rank2 = FitLowRankNoise(params, train, 2, 0, /*max_batch=*/300);
  const GpParameters full = FitLowRankNoise(params, train, kF, 0, /*max_batch=*/300);
  ASSERT_EQ(rank2.config().noise_rank, 2);
  ASSERT_EQ(full.config().noise_rank, kF);
  const double nll2 = CalcMeanNll(rank2, val), nll_full = CalcMeanNll(full, val);
  EXPECT_LT(nll2, diagonal_nll - 0.3) << "per-step noise " << diagonal_nll;
  EXPECT_LT(nll_full, nll2);
  EXPECT_GT(nll_full, true_nll - 0.05) << "true " << true_nll;
  const std::int64_t N = train.num_windows();
  GpWorkspace ws(full.config(), static_cast<int>(N));
  std::vector<std::int64_t> all(N);
  for (std::int64_t i = 0; i < N; ++i) all[i] = i;
  const GpLayout& layout = full.layout();
  const GpPredictor predictor(params);
  GpPrediction p(config);
  for (int g = 0; g < G; ++g) {
    const GpConstBlockView a = params.view(g), b = full.view(g);
    EXPECT_EQ(MatrixXd(a.Z(0)), MatrixXd(b.Z(0)));
    EXPECT_EQ(MatrixXd(a.W()), MatrixXd(b.W()));
    EXPECT_EQ(MatrixXd(a.m()), MatrixXd(b.m()));
    EXPECT_EQ(MatrixXd(a.C(1)), MatrixXd(b.C(1)));
    EXPECT_EQ(VectorXd(a.rho_l()), VectorXd(b.rho_l()));
    GatherWindows(train, g, all, ws.x.leftCols(N), ws.y.leftCols(N));
    MatrixXd scatter = MatrixXd::Zero(kF, kF);
    for (std::int64_t n = 0; n < N; ++n) {
      predictor.Predict(g, ws.x.col(n), &p);
      const VectorXd r = ws.y.col(n) - p.mean;
      scatter += r * r.transpose() + p.CovF();
    }
    const GpHyper h = CalcGpHyper(full.config(), b);
    MatrixXd sigma = h.noise_factor * h.noise_factor.transpose();
    sigma.diagonal() += h.tau;
    EXPECT_TRUE(testing::CompareMatricesRelative(sigma, scatter / N, 1e-6)) << "group " << g;
    std::vector<double> grad(layout.size);
    auto noise_gradient = [&](const GpParameters& q) {
      EXPECT_TRUE(CalcGroupElbo(q.config(), layout, q.group(g), ws.x.leftCols(N), ws.y.leftCols(N),
                                N, &ws, grad.data())
                      .ok);
      double worst = 0;
      for (std::int64_t i = layout.rho_t; i < layout.rho_t + kF; ++i)
        worst = std::max(worst, std::abs(grad[i]));
      for (std::int64_t i = layout.noise_u; i < layout.num_hyper; ++i)
        worst = std::max(worst, std::abs(grad[i]));
      return worst;
    };
    GpParameters moved = full;
    moved.view(g).U() *= 1.1;
    EXPECT_LT(noise_gradient(full), 1e-4 * noise_gradient(moved)) << "group " << g;
  }
  EXPECT_THROW(FitLowRankNoise(rank2, train, 2), std::invalid_argument);
  EXPECT_THROW(FitLowRankNoise(params, train, kF + 1), std::invalid_argument);
}

// Factor analysis of an exact covariance ΛΛᵀ + diag(ψ) recovers it, at the optimum
// −½ (log|C| + F), the EM never lowering the likelihood on the way.
TEST(FitLowRankNoise, FactorAnalysisRecoversAnExactFactorModel) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n01;
  const int F = 12, r = 3;
  const MatrixXd Lambda = MatrixXd::NullaryExpr(F, r, [&] { return n01(rng); });
  const VectorXd psi = VectorXd::NullaryExpr(F, [&] { return 0.1 + 0.2 * std::abs(n01(rng)); });
  MatrixXd C = Lambda * Lambda.transpose();
  C.diagonal() += psi;
  const FactorAnalysis fa = FitFactorAnalysis(C, r, 1e-6, 5000, 1e-14);
  MatrixXd fitted = fa.loadings * fa.loadings.transpose();
  EXPECT_TRUE(testing::CompareMatricesRelative(fitted, Lambda * Lambda.transpose(), 1e-5));
  EXPECT_TRUE(testing::CompareMatricesRelative(fa.psi, psi, 1e-5));
  const double optimum =
      -0.5 * (2 * MatrixXd(C.llt().matrixL()).diagonal().array().log().sum() + F);
  EXPECT_NEAR(fa.log_likelihood, optimum, 1e-8 * std::abs(optimum));
  double previous = -std::numeric_limits<double>::infinity();
  for (int iterations = 1; iterations <= 30; ++iterations) {
    const double ll = FitFactorAnalysis(C, r, 1e-6, iterations, 0.0).log_likelihood;
    EXPECT_GE(ll, previous - 1e-12) << iterations;
    previous = ll;
  }
  EXPECT_THROW(FitFactorAnalysis(C, 0, 1e-6), std::invalid_argument);
  EXPECT_THROW(FitFactorAnalysis(C.leftCols(5), 2, 1e-6), std::invalid_argument);
}

TEST(Train, DeterministicAndIndependentOfThreadCount) {
  const int G = 3;
  const Synthetic s = MakeSynthetic(G);
  const GpTrainingData train = Subset(s.data, s.train);
  TrainOptions options = SmallOptions();
  options.max_epochs = 2;
  GpParameters init(SmallConfig(), G);
  InitializeGpParameters(options, train, &init);
  std::vector<VectorXd> results;
  for (int threads : {1, 2, 1}) {
    GpParameters params = init;
    options.num_threads = threads;
    const TrainSummary summary = Train(options, train, &params);
    ASSERT_NE(summary.status, TrainStatus::kFailed) << summary.message;
    results.push_back(params.data());
  }
  EXPECT_TRUE((results[0].array() == results[1].array()).all()) << "1 vs 2 threads";
  EXPECT_TRUE((results[0].array() == results[2].array()).all()) << "repeat";
  EXPECT_FALSE((results[0].array() == init.data().array()).all());
  // Initialisation is deterministic and thread independent too.
  GpParameters again(SmallConfig(), G);
  options.num_threads = 2;
  InitializeGpParameters(options, train, &again);
  EXPECT_TRUE((again.data().array() == init.data().array()).all());
}

TEST(Train, FailingGroupStopsWithClearErrorAndFiniteParameters) {
  const int G = 3;
  Synthetic s = MakeSynthetic(G);
  GpTrainingData train = Subset(s.data, s.train);
  TrainOptions options = SmallOptions();
  GpParameters params(SmallConfig(), G);
  InitializeGpParameters(options, train, &params);
  // Poison group 1's data after initialisation: every minibatch of it is non-finite.
  for (std::int64_t t = 0; t < kSplit; t += 7) train.series(1, t) = std::nanf("");
  const VectorXd group1_before = Eigen::Map<const VectorXd>(params.group(1), params.layout().size);
  options.max_consecutive_failures = 3;
  const TrainSummary summary = Train(options, train, &params);
  EXPECT_EQ(summary.status, TrainStatus::kFailed);
  EXPECT_NE(summary.message.find("group 1 failed 3 consecutive updates"), std::string::npos)
      << summary.message;
  EXPECT_EQ(summary.num_skipped_updates, 3);
  EXPECT_TRUE(params.data().allFinite());
  EXPECT_TRUE((Eigen::Map<const VectorXd>(params.group(1), params.layout().size).array() ==
               group1_before.array())
                  .all());
}

TEST(Train, KMeansFindsSeparatedClusters) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n01;
  MatrixXd truth(2, 3);
  truth << 0, 10, 0, 0, 0, 10;
  MatrixXd points(2, 300);
  for (int j = 0; j < 300; ++j) {
    // Two scalar draws (not an Eigen::Vector2d temporary, which GCC 12 with AVX flags wrongly
    // reports under -Warray-bounds).
    const double dx = n01(rng), dy = n01(rng);
    points(0, j) = truth(0, j % 3) + 0.1 * dx;
    points(1, j) = truth(1, j % 3) + 0.1 * dy;
  }
  const MatrixXd c = CalcKMeans(points, 3, 100, 9);
  for (int k = 0; k < 3; ++k) {
    double best = 1e9;
    for (int j = 0; j < 3; ++j) best = std::min(best, (c.col(j) - truth.col(k)).norm());
    EXPECT_LT(best, 0.05) << k;
  }
  // Fewer distinct points than clusters: coincident centres are pulled apart by ~1e-6 (train.h),
  // far beyond rounding (a nudge of a few ulps, 1e-16, would leave K_uu singular to working
  // precision) and still at the data.
  MatrixXd same = MatrixXd::Ones(2, 10);
  const MatrixXd c2 = CalcKMeans(same, 4, 10, 2);
  double closest = 1e300, farthest_from_data = 0.0;
  for (int a = 0; a < 4; ++a) {
    farthest_from_data = std::max(farthest_from_data, (c2.col(a) - same.col(0)).norm());
    for (int b = 0; b < a; ++b) closest = std::min(closest, (c2.col(a) - c2.col(b)).norm());
  }
  EXPECT_GT(closest, 1e-8);
  EXPECT_LT(farthest_from_data, 1e-5);
}

TEST(Train, OptionsAndDataAreChecked) {
  TrainOptions o;
  std::string error;
  EXPECT_TRUE(o.IsValid(&error));
  o.minibatch_size = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_EQ(error, "TrainOptions::minibatch_size = 0; must be > 0");
  o = TrainOptions{};
  o.warmup_epochs = 50;
  EXPECT_FALSE(o.IsValid(&error));
  GpTrainingData d;
  d.input_size = 2;
  d.output_size = 2;
  d.series = Eigen::MatrixXf::Zero(1, 10);
  d.window_starts = {0, 6, 7};
  EXPECT_FALSE(d.IsValid(&error));
  EXPECT_NE(error.find("window_starts[2] = 7"), std::string::npos) << error;
  GpParameters params(SmallConfig(), 1);
  EXPECT_THROW(Train(TrainOptions{}, d, &params), std::invalid_argument);
}

}  // namespace
}  // namespace foresight
