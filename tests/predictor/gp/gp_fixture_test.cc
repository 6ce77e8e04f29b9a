// Tests predictor/src/gp/gp_elbo.cc and gp_predict.cc against the GPyTorch 1.8.1 fixtures in
// ../shared/fixtures (gp_small.json, gp_p1_group.json; see that folder's README.md).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/gp.h"

namespace foresight {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using testing::CompareMatricesRelative;
using testing::FixturesDir;
using testing::JsonToMatrix;
using testing::JsonToVector;
using testing::LoadJson;

constexpr double kSmallTolerance = 1e-9;  // relative, fixtures README
constexpr double kP1Tolerance = 1e-9;     // relative: mean, cov_y, latent_mean
constexpr double kP1VarTolerance = 1e-8;  // relative: latent_var (ill-conditioned)

// a[i] of a 3-D nested list as a matrix.
MatrixXd Slice(const nlohmann::json& j, int i) { return JsonToMatrix(j[i]); }

// Loads a variant's raw parameters into a one-group model with GPyTorch's constants.
GpParameters LoadRaw(const nlohmann::json& raw, const nlohmann::json& sizes, bool natural_form,
                     const nlohmann::json* constrained = nullptr) {
  GpConfig config;
  config.input_size = sizes["H"];
  config.output_size = sizes["F"];
  config.num_latents = sizes["L"];
  config.num_inducing = sizes["M"];
  config.shared_inducing = sizes["n_inducing_sets"].get<int>() == 1;
  config.scaled_linear = true;
  config.SetGpytorch181Constants();
  GpParameters params(config, 1);
  GpBlockView v = params.view(0);
  for (int s = 0; s < config.num_inducing_sets(); ++s) {
    v.Z(s) = Slice(raw["inducing_points"], s).transpose();
  }
  v.rho_l() = JsonToVector(raw["matern_raw_lengthscale"]);
  v.rho_s() = JsonToVector(raw["matern_raw_outputscale"]);
  v.rho_o() = JsonToVector(raw["linear_raw_outputscale"]);
  v.rho_v() = JsonToVector(raw["linear_raw_variance"]);
  v.c() = JsonToVector(raw["mean_constant"]);
  v.W() = JsonToMatrix(raw["W"]);
  v.rho_t() = JsonToVector(raw["raw_task_noises"]);
  v.rho_0() = raw["raw_noise"][0].get<double>();
  if (!natural_form) {
    v.m() = JsonToMatrix(raw["variational_mean"]).transpose();
    for (int l = 0; l < config.num_latents; ++l) v.C(l) = Slice(raw["chol_variational_covar"], l);
  } else {
    v.m() = JsonToMatrix((*constrained)["variational_mean"]).transpose();
    for (int l = 0; l < config.num_latents; ++l) {
      v.C(l) = Slice((*constrained)["chol_variational_covar"], l);
    }
  }
  return params;
}

class GpSmallFixture : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override {
    const nlohmann::json all = LoadJson(FixturesDir() / "gp_small.json");
    variant_ = all["variants"][GetParam()];
    const auto& data = variant_["data"];
    const MatrixXd X = JsonToMatrix(data["X"]), Y = JsonToMatrix(data["Y"]);
    const auto idx = data["batch_indices"];
    const int B = static_cast<int>(idx.size());
    xb_.resize(X.cols(), B);
    yb_.resize(Y.cols(), B);
    for (int j = 0; j < B; ++j) {
      xb_.col(j) = X.row(idx[j].get<int>()).transpose();
      yb_.col(j) = Y.row(idx[j].get<int>()).transpose();
    }
    num_data_ = variant_["sizes"]["N"].get<double>();
  }
  nlohmann::json variant_;
  MatrixXd xb_, yb_;
  double num_data_ = 0;
};

TEST_P(GpSmallFixture, ElboMarginalsAndGradients) {
  GpParameters params = LoadRaw(variant_["raw"], variant_["sizes"], false);
  const GpConfig& config = params.config();
  const GpLayout& layout = params.layout();
  GpWorkspace ws(config, 16);
  std::vector<double> grad(layout.size);
  const GpEvalStatus st =
      CalcGroupElbo(config, layout, params.group(0), xb_, yb_, num_data_, &ws, grad.data());
  ASSERT_TRUE(st.ok) << st.message;
  const auto& ex = variant_["expected"];
  const int B = 16;
  EXPECT_NEAR(ws.elbo, ex["elbo_sum"].get<double>(),
              kSmallTolerance * std::abs(ex["elbo_sum"].get<double>()));
  EXPECT_NEAR(ws.ell, ex["ell_sum"].get<double>(),
              kSmallTolerance * std::abs(ex["ell_sum"].get<double>()));
  EXPECT_TRUE(CompareMatricesRelative(ws.kl, JsonToVector(ex["kl_per_latent"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(ws.latent_mean.leftCols(B),
                                      JsonToMatrix(ex["train_latent_mean"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(ws.latent_var.leftCols(B),
                                      JsonToMatrix(ex["train_latent_var"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(ws.task_mean.leftCols(B).transpose(),
                                      JsonToMatrix(ex["train_task_mean"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(ws.task_var.leftCols(B).transpose(),
                                      JsonToMatrix(ex["train_task_var"]), kSmallTolerance));

  // Raw gradients, straight from GPyTorch's autograd.
  const GpConstBlockView gv(config, layout, grad.data());
  const GpConstBlockView pv = params.view(0);
  const auto& gr = ex["grad_raw"];
  for (int s = 0; s < config.num_inducing_sets(); ++s) {
    EXPECT_TRUE(CompareMatricesRelative(gv.Z(s).transpose(), Slice(gr["inducing_points"], s),
                                        kSmallTolerance))
        << "Z set " << s;
  }
  EXPECT_TRUE(CompareMatricesRelative(gv.rho_l(), JsonToVector(gr["matern_raw_lengthscale"]),
                                      kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(gv.rho_s(), JsonToVector(gr["matern_raw_outputscale"]),
                                      kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(gv.rho_o(), JsonToVector(gr["linear_raw_outputscale"]),
                                      kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(gv.rho_v(), JsonToVector(gr["linear_raw_variance"]),
                                      kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(gv.c(), JsonToVector(gr["mean_constant"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(gv.W(), JsonToMatrix(gr["W"]), kSmallTolerance));
  EXPECT_TRUE(
      CompareMatricesRelative(gv.rho_t(), JsonToVector(gr["raw_task_noises"]), kSmallTolerance));
  EXPECT_NEAR(gv.rho_0(), gr["raw_noise"][0].get<double>(),
              kSmallTolerance * std::abs(gr["raw_noise"][0].get<double>()));
  EXPECT_TRUE(CompareMatricesRelative(gv.m().transpose(), JsonToMatrix(gr["variational_mean"]),
                                      kSmallTolerance));
  for (int l = 0; l < config.num_latents; ++l) {
    EXPECT_TRUE(
        CompareMatricesRelative(gv.C(l), Slice(gr["chol_variational_covar"], l), kSmallTolerance))
        << "C " << l;
  }

  // Constrained gradients: ∂/∂θ = (∂/∂ρ) / sg(ρ); for v = o·v', ∂/∂v = (∂/∂o)/v'.
  const auto& gc = ex["grad_constrained"];
  auto sg = [](const VectorXd& r) {
    return r.unaryExpr([](double x) { return internal::Logistic(x); }).eval();
  };
  auto sp = [](const VectorXd& r) {
    return r.unaryExpr([](double x) { return internal::Softplus(x); }).eval();
  };
  EXPECT_TRUE(CompareMatricesRelative(gv.rho_l().cwiseQuotient(sg(pv.rho_l())),
                                      JsonToVector(gc["lengthscale"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(gv.rho_s().cwiseQuotient(sg(pv.rho_s())),
                                      JsonToVector(gc["matern_outputscale"]), kSmallTolerance));
  const VectorXd grad_o = gv.rho_o().cwiseQuotient(sg(pv.rho_o()));
  EXPECT_TRUE(
      CompareMatricesRelative(grad_o, JsonToVector(gc["linear_outputscale"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(gv.rho_v().cwiseQuotient(sg(pv.rho_v())),
                                      JsonToVector(gc["linear_base_variance"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(grad_o.cwiseQuotient(sp(pv.rho_v())),
                                      JsonToVector(gc["linear_variance"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(gv.rho_t().cwiseQuotient(sg(pv.rho_t())),
                                      JsonToVector(gc["task_noises"]), kSmallTolerance));
  EXPECT_NEAR(gv.rho_0() / internal::Logistic(pv.rho_0()), gc["global_noise"][0].get<double>(),
              kSmallTolerance * std::abs(gc["global_noise"][0].get<double>()));
  EXPECT_TRUE(CompareMatricesRelative(gv.W(), JsonToMatrix(gc["W"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(gv.c(), JsonToVector(gc["mean_constant"]), kSmallTolerance));

  // Constrained values.
  const GpHyper hp = CalcGpHyper(config, pv);
  const auto& cons = variant_["constrained"];
  EXPECT_TRUE(CompareMatricesRelative(hp.lengthscale, JsonToVector(cons["lengthscale"]), 1e-14));
  EXPECT_TRUE(CompareMatricesRelative(hp.linear, JsonToVector(cons["linear_variance"]), 1e-14));
  EXPECT_TRUE(CompareMatricesRelative(hp.tau, JsonToVector(cons["tau"]), 1e-14));
}

TEST_P(GpSmallFixture, Prediction) {
  GpParameters params = LoadRaw(variant_["raw"], variant_["sizes"], false);
  const GpConfig& config = params.config();
  GpPredictor predictor(params);
  GpPrediction p(config);
  const MatrixXd X_test = JsonToMatrix(variant_["data"]["X_test"]);
  const auto& ex = variant_["expected"]["predict"];
  MatrixXd lm(X_test.rows(), config.num_latents), lv(X_test.rows(), config.num_latents),
      mean(X_test.rows(), config.output_size);
  for (int i = 0; i < X_test.rows(); ++i) {
    predictor.Predict(0, X_test.row(i).transpose(), &p);
    lm.row(i) = p.latent_mean.transpose();
    lv.row(i) = p.latent_var.transpose();
    mean.row(i) = p.mean.transpose();
    EXPECT_TRUE(CompareMatricesRelative(p.CovF(), Slice(ex["cov_f"], i), kSmallTolerance)) << i;
    EXPECT_TRUE(CompareMatricesRelative(p.CovY(), Slice(ex["cov_y"], i), kSmallTolerance)) << i;
  }
  EXPECT_TRUE(CompareMatricesRelative(lm, JsonToMatrix(ex["latent_mean"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(lv, JsonToMatrix(ex["latent_var"]), kSmallTolerance));
  EXPECT_TRUE(CompareMatricesRelative(mean, JsonToMatrix(ex["mean"]), kSmallTolerance));
}

TEST_P(GpSmallFixture, NaturalGradientStep) {
  GpParameters params = LoadRaw(variant_["raw"], variant_["sizes"], false);
  const GpConfig& config = params.config();
  const GpLayout& layout = params.layout();
  GpWorkspace ws(config, 16);
  const auto& raw = variant_["raw"];
  const auto& ng = variant_["expected"]["ngd"];
  ASSERT_TRUE(CalcGroupElbo(config, layout, params.group(0), xb_, yb_, num_data_, &ws, nullptr).ok);
  // The starting natural form equals the fixture's: a step of length 0 (on a copy of the block)
  // leaves in ws the natural parameters the library computes from the loaded (m, C), and maps
  // them back to the same (m, C).
  {
    const GpParameters copy = params;
    std::vector<double> block(copy.group(0), copy.group(0) + layout.size);
    const GpEvalStatus st0 = ApplyNaturalGradientStep(config, layout, 0.0, &ws, block.data());
    ASSERT_TRUE(st0.ok) << st0.message;
    EXPECT_TRUE(CompareMatricesRelative(ws.h.transpose(), JsonToMatrix(raw["natural_vec"]),
                                        kSmallTolerance));
    const GpConstBlockView v0(config, layout, block.data());
    for (int l = 0; l < config.num_latents; ++l) {
      EXPECT_TRUE(CompareMatricesRelative(-0.5 * ws.lambda[l], Slice(raw["natural_mat"], l),
                                          kSmallTolerance))
          << l;
      EXPECT_TRUE(CompareMatricesRelative(v0.C(l), copy.view(0).C(l), 1e-12)) << l;
    }
    EXPECT_TRUE(CompareMatricesRelative(v0.m(), copy.view(0).m(), 1e-12));
  }
  const GpEvalStatus st =
      ApplyNaturalGradientStep(config, layout, ng["lr"].get<double>(), &ws, params.group(0));
  ASSERT_TRUE(st.ok) << st.message;
  const GpConstBlockView v = params.view(0);
  EXPECT_TRUE(
      CompareMatricesRelative(ws.h.transpose(), JsonToMatrix(ng["natural_vec"]), kSmallTolerance));
  for (int l = 0; l < config.num_latents; ++l) {
    EXPECT_TRUE(
        CompareMatricesRelative(-0.5 * ws.lambda[l], Slice(ng["natural_mat"], l), kSmallTolerance))
        << l;
    EXPECT_TRUE(
        CompareMatricesRelative(v.C(l), Slice(ng["chol_variational_covar"], l), kSmallTolerance))
        << l;
  }
  EXPECT_TRUE(CompareMatricesRelative(v.m().transpose(), JsonToMatrix(ng["variational_mean"]),
                                      kSmallTolerance));
  ASSERT_TRUE(CalcGroupElbo(config, layout, params.group(0), xb_, yb_, num_data_, &ws, nullptr).ok);
  const double after = ng["elbo_sum_after"].get<double>();
  EXPECT_NEAR(ws.elbo, after, kSmallTolerance * std::abs(after));
}

TEST_P(GpSmallFixture, NaturalFormRoundTrip) {
  // The fixture's starting natural parameters map back to (m, C) by the reversal Cholesky.
  const auto& raw = variant_["raw"];
  const int L = variant_["sizes"]["L"], M = variant_["sizes"]["M"];
  for (int l = 0; l < L; ++l) {
    const VectorXd h = JsonToMatrix(raw["natural_vec"]).row(l).transpose();
    const MatrixXd Lambda = -2.0 * Slice(raw["natural_mat"], l);
    VectorXd m(M);
    MatrixXd C(M, M);
    ASSERT_TRUE(NaturalToMeanChol(h, Lambda, m, C));
    EXPECT_TRUE(CompareMatricesRelative(C, Slice(raw["chol_variational_covar"], l), 1e-12));
    EXPECT_TRUE(CompareMatricesRelative(m, JsonToMatrix(raw["variational_mean"]).row(l).transpose(),
                                        1e-12));
  }
}

INSTANTIATE_TEST_SUITE_P(Variants, GpSmallFixture, ::testing::Values(0, 1), [](const auto& info) {
  return info.param == 0 ? "SharedZ" : "PerLatentZ";
});

TEST(GpP1Fixture, PredictionMatchesGpytorch) {
  const nlohmann::json f = LoadJson(FixturesDir() / "gp_p1_group.json");
  GpParameters params = LoadRaw(f["raw"], f["sizes"], true, &f["constrained"]);
  const GpConfig& config = params.config();
  GpPredictor predictor(params);
  GpPrediction p(config);
  const MatrixXd X_test = JsonToMatrix(f["X_test"]);
  const auto& ex = f["expected"];
  const int n = static_cast<int>(X_test.rows());
  MatrixXd lm(n, 3), lv(n, 3), mean(n, 50);
  for (int i = 0; i < n; ++i) {
    predictor.Predict(0, X_test.row(i).transpose(), &p);
    lm.row(i) = p.latent_mean.transpose();
    lv.row(i) = p.latent_var.transpose();
    mean.row(i) = p.mean.transpose();
    EXPECT_TRUE(CompareMatricesRelative(p.CovY(), Slice(ex["cov_y"], i), kP1Tolerance)) << i;
  }
  EXPECT_TRUE(CompareMatricesRelative(mean, JsonToMatrix(ex["mean"]), kP1Tolerance));
  EXPECT_TRUE(CompareMatricesRelative(lm, JsonToMatrix(ex["latent_mean"]), kP1Tolerance));
  EXPECT_TRUE(CompareMatricesRelative(lv, JsonToMatrix(ex["latent_var"]), kP1VarTolerance));
}

TEST(GpP1Fixture, NaturalFormMatchesStoredMeanChol) {
  const nlohmann::json f = LoadJson(FixturesDir() / "gp_p1_group.json");
  for (int l = 0; l < 3; ++l) {
    const VectorXd h = JsonToMatrix(f["raw"]["natural_vec"]).row(l).transpose();
    const MatrixXd Lambda = -2.0 * Slice(f["raw"]["natural_mat"], l);
    VectorXd m(25);
    MatrixXd C(25, 25);
    ASSERT_TRUE(NaturalToMeanChol(h, Lambda, m, C));
    EXPECT_TRUE(
        CompareMatricesRelative(C, Slice(f["constrained"]["chol_variational_covar"], l), 1e-8));
    EXPECT_TRUE(CompareMatricesRelative(
        m, JsonToMatrix(f["constrained"]["variational_mean"]).row(l).transpose(), 1e-8));
  }
}

}  // namespace
}  // namespace foresight
