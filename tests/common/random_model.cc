// Implementation of tests/common/random_model.h.
#include "common/random_model.h"

#include <random>

#include "common/test_util.h"
#include "foresight/predictor/dataset.h"

namespace foresight::testing {

void RandomizeGpParameters(std::uint64_t seed, GpParameters* params) {
  const GpConfig& config = params->config();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int g = 0; g < params->num_groups(); ++g) {
    GpBlockView v = params->view(g);
    for (int s = 0; s < config.num_inducing_sets(); ++s) {
      v.Z(s) = Eigen::MatrixXd::NullaryExpr(config.input_size, config.num_inducing,
                                            [&] { return normal(rng); });
    }
    v.W() = Eigen::MatrixXd::NullaryExpr(config.num_latents, config.output_size,
                                         [&] { return 0.5 * normal(rng); });
    v.m() = Eigen::MatrixXd::NullaryExpr(config.num_inducing, config.num_latents,
                                         [&] { return normal(rng); });
    v.rho_t().setConstant(-3.0);
    v.rho_0() = -4.0;
    for (int l = 0; l < config.num_latents; ++l) v.C(l) *= 0.3;
    v.U() = Eigen::MatrixXd::NullaryExpr(config.output_size, config.noise_rank,
                                         [&] { return 0.15 * normal(rng); });
  }
}

PredictorModel MakeRandomModel(int H, int F, std::uint64_t seed, int noise_rank) {
  MotionSet set;
  set.motions.push_back(DownsampleTo25Hz(ReadMotion(DataRoot(), SequenceId{"S1", "walking", 1})));
  PredictorModel model;
  model.norm = CalcFeatureNormalization(Representation::kSixD, set);
  model.window = WindowOptions{H, F, 1};
  GpConfig config;
  config.input_size = H;
  config.output_size = F;
  config.num_inducing = 8;
  config.noise_rank = noise_rank;
  model.params = GpParameters(config, model.norm.num_groups());
  RandomizeGpParameters(seed, &model.params);
  model.provenance.training_subjects = {"S1"};
  model.provenance.training_files = {"S1/walking_1"};
  model.provenance.validation = "test";
  model.provenance.command = "test";
  return model;
}

}  // namespace foresight::testing
