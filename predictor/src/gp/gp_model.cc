// Implementation of the configuration, layout and parameter parts of foresight/predictor/gp.h.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "foresight/predictor/error.h"
#include "foresight/predictor/gp.h"

namespace foresight {

std::string GpKernelToString(GpKernel kernel) {
  switch (kernel) {
    case GpKernel::kMatern32:
      return "matern32";
    case GpKernel::kMatern52:
      return "matern52";
    case GpKernel::kRbf:
      return "rbf";
  }
  return "unknown";
}

bool StringToGpKernel(std::string_view name, GpKernel* kernel) {
  for (GpKernel k : {GpKernel::kMatern32, GpKernel::kMatern52, GpKernel::kRbf}) {
    if (name == GpKernelToString(k)) {
      *kernel = k;
      return true;
    }
  }
  return false;
}

namespace {
template <typename T>
bool Fail(std::string* error, const char* field, T value, const char* constraint) {
  if (error != nullptr) {
    std::ostringstream os;
    os << "GpConfig::" << field << " = " << value << "; " << constraint;
    *error = os.str();
  }
  return false;
}
}  // namespace

bool GpConfig::IsValid(std::string* error) const {
  if (input_size <= 0) return Fail(error, "input_size", input_size, "must be > 0");
  if (output_size <= 0) return Fail(error, "output_size", output_size, "must be > 0");
  if (num_latents <= 0) return Fail(error, "num_latents", num_latents, "must be > 0");
  if (num_inducing <= 0) return Fail(error, "num_inducing", num_inducing, "must be > 0");
  if (noise_rank < 0 || noise_rank > output_size) {
    return Fail(error, "noise_rank", noise_rank, "must be in [0, output_size]");
  }
  if (!(jitter_u >= 0)) return Fail(error, "jitter_u", jitter_u, "must be >= 0");
  if (!(jitter_f >= 0)) return Fail(error, "jitter_f", jitter_f, "must be >= 0");
  if (!(jitter_y >= 0)) return Fail(error, "jitter_y", jitter_y, "must be >= 0");
  if (!(noise_floor >= 0)) return Fail(error, "noise_floor", noise_floor, "must be >= 0");
  if (!(cholesky_retry_jitter > 0)) {
    return Fail(error, "cholesky_retry_jitter", cholesky_retry_jitter, "must be > 0");
  }
  if (cholesky_max_retries < 0) {
    return Fail(error, "cholesky_max_retries", cholesky_max_retries, "must be >= 0");
  }
  if (scaled_linear && !linear_term) {
    return Fail(error, "scaled_linear", "true", "needs linear_term = true");
  }
  return true;
}

void GpConfig::SetGpytorch181Constants() {
  jitter_u = 1e-3;
  jitter_f = 1e-4;
  jitter_y = 1e-8;
  noise_floor = static_cast<double>(1e-4f);  // 9.999999747378752e-05
  cholesky_retry_jitter = 1e-8;
  cholesky_max_retries = 3;
}

GpLayout::GpLayout(const GpConfig& config) {
  std::string error;
  FORESIGHT_THROW_UNLESS(config.IsValid(&error), error);
  const std::int64_t H = config.input_size, F = config.output_size, L = config.num_latents,
                     M = config.num_inducing;
  std::int64_t at = 0;
  z = at;
  at += config.num_inducing_sets() * H * M;
  rho_l = at;
  at += L;
  rho_s = at;
  at += L;
  if (config.linear_term) {
    rho_v = at;
    at += L;
  }
  if (config.scaled_linear) {
    rho_o = at;
    at += L;
  }
  c = at;
  at += L;
  w = at;
  at += L * F;
  rho_t = at;
  at += F;
  rho_0 = at;
  at += 1;
  if (config.noise_rank > 0) {
    noise_u = at;
    at += F * config.noise_rank;
  }
  num_hyper = at;
  m = at;
  at += M * L;
  chol = at;
  at += L * M * M;
  size = at;
}

GpHyper CalcGpHyper(const GpConfig& config, const GpConstBlockView& view) {
  using internal::Softplus;
  const int L = config.num_latents;
  GpHyper hp;
  hp.lengthscale = view.rho_l().unaryExpr([](double x) { return Softplus(x); });
  hp.scale = view.rho_s().unaryExpr([](double x) { return Softplus(x); });
  hp.linear = Eigen::VectorXd::Zero(L);
  if (config.linear_term) {
    hp.linear = view.rho_v().unaryExpr([](double x) { return Softplus(x); });
    if (config.scaled_linear) {
      hp.linear.array() *= view.rho_o().unaryExpr([](double x) { return Softplus(x); }).array();
    }
  }
  const double sigma0 = config.shared_noise ? Softplus(view.rho_0()) + config.noise_floor : 0.0;
  hp.tau =
      view.rho_t().unaryExpr([&](double x) { return Softplus(x) + config.noise_floor + sigma0; });
  hp.noise_factor = view.U();
  return hp;
}

GpParameters::GpParameters(const GpConfig& config, int num_groups)
    : config_(config), layout_(config), num_groups_(num_groups) {
  FORESIGHT_THROW_UNLESS(num_groups >= 0, "num_groups = " + std::to_string(num_groups));
  data_ = Eigen::VectorXd::Zero(std::int64_t{num_groups} * layout_.size);
  for (int g = 0; g < num_groups; ++g) {
    GpBlockView v = view(g);
    for (int l = 0; l < config.num_latents; ++l) v.C(l).setIdentity();
  }
}

GpParameters WithNoiseModel(const GpParameters& params, bool shared_noise, int noise_rank) {
  GpConfig config = params.config();
  config.shared_noise = shared_noise;
  config.noise_rank = noise_rank;
  GpParameters out(config, params.num_groups());  // validates the rank
  const GpLayout &from = params.layout(), &to = out.layout();
  // The layouts agree up to ρ_0 and from (m, C) on; U sits between them.
  const std::int64_t prefix = from.rho_0 + 1;
  FORESIGHT_DEMAND(to.rho_0 + 1 == prefix && from.size - from.m == to.size - to.m);
  const int r = std::min(params.config().noise_rank, noise_rank);
  for (int g = 0; g < params.num_groups(); ++g) {
    const double* a = params.group(g);
    double* b = out.group(g);
    std::copy(a, a + prefix, b);
    std::copy(a + from.m, a + from.size, b + to.m);
    if (r > 0) out.view(g).U().leftCols(r) = params.view(g).U().leftCols(r);
  }
  return out;
}

std::int64_t GpParameters::CountGpytorchParameters() const {
  // GPyTorch stores, per group: inducing points, raw lengthscale and outputscales, the linear
  // variance (and its ScaleKernel outputscale), the constant mean, W, task and global noise, and
  // the natural variational parameters (M vector + full M x M matrix per latent).
  const std::int64_t L = config_.num_latents, M = config_.num_inducing;
  std::int64_t per_group = layout_.num_hyper + L * M + L * M * M;
  return per_group * num_groups_;
}

}  // namespace foresight
