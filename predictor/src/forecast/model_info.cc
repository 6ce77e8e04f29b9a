// MakeModelInfoJson (model_info.h).
#include "foresight/predictor/model_info.h"

#include <algorithm>
#include <cstdio>

#include "foresight/predictor/calibration.h"
#include "foresight/predictor/rotation.h"

namespace foresight {

nlohmann::json MakeModelInfoJson(const PredictorModel& model, const std::string& path) {
  const GpConfig& c = model.params.config();
  const ModelProvenance& p = model.provenance;
  nlohmann::json out = {
      {"model", path},
      {"representation", RepresentationToString(model.norm.representation)},
      {"num_groups", model.params.num_groups()},
      {"num_input_frames", c.input_size},
      {"num_output_frames", c.output_size},
      {"num_latents", c.num_latents},
      {"num_inducing", c.num_inducing},
      {"kernel", GpKernelToString(c.kernel) + (c.linear_term ? " + linear" : "")},
      {"shared_inducing", c.shared_inducing},
      {"whitened", c.whitened},
      // train --noise's names: shared, per_task, low_rank (per-step noise plus U Uᵀ).
      {"noise", c.noise_rank > 0 ? (c.shared_noise ? "shared+low_rank" : "low_rank")
                                 : (c.shared_noise ? "shared" : "per_task")},
      {"noise_rank", c.noise_rank},
      {"num_parameters_gpytorch", model.params.CountGpytorchParameters()},
      {"num_stored_doubles", model.params.data().size()},
      {"protocol", p.protocol},
      {"training_subjects", p.training_subjects},
      {"num_training_files", p.training_files.size()},
      {"num_training_windows", p.num_training_windows},
      {"validation", p.validation},
      {"epochs", p.epochs},
      {"best_epoch", p.best_epoch},
      {"best_val_nll", p.best_val_nll},
      {"train_seconds", p.train_seconds},
      {"seed", p.seed},
      {"command", p.command},
  };
  if (model.root.has_value()) {
    const GpConfig& rc = model.root->params.config();
    out["root"] = {{"num_past_poses", model.root->num_past_poses},
                   {"num_inducing", rc.num_inducing},
                   {"num_latents", rc.num_latents},
                   {"num_stored_doubles", model.root->params.data().size()},
                   {"variance_model", model.root->noise_a.size() > 0},
                   {"variance_speed_edges", model.root->noise_bin_edges}};
  } else {
    out["root"] = nullptr;
  }
  out["calibration"] = {{"feature_scale", model.calibration.feature_scale},
                        {"position_scale", model.calibration.position_scale},
                        {"activity_edges", model.calibration.activity_edges},
                        {"activity_position_scale", model.calibration.activity_position_scale},
                        {"fitted_on", model.calibration.fitted_on}};
  out["calibration"]["frozen_position_scale"] = model.calibration.frozen_position_scale;
  out["calibration"]["frozen_activity_position_scale"] =
      model.calibration.frozen_activity_position_scale;
  auto mixture = [](const ScaleMixture& mix) {
    return mix.empty()
               ? nlohmann::json(nullptr)
               : nlohmann::json{{"weight", mix.weight}, {"narrow", mix.narrow}, {"wide", mix.wide}};
  };
  out["calibration"]["scale_mixture"] = mixture(model.calibration.scale_mixture);
  out["calibration"]["activity_feature_scale"] = model.calibration.activity_feature_scale;
  nlohmann::json bins = nlohmann::json::array();
  for (const ScaleMixture& m : model.calibration.activity_scale_mixture) bins.push_back(mixture(m));
  out["calibration"]["activity_scale_mixture"] = bins;
  return out;
}

std::string DescribeScaleMixture(const ScaleMixture& mixture) {
  const std::size_t F = mixture.weight.size();
  if (F == 0) return "none";
  std::string out;
  for (std::size_t k : {std::size_t{0}, F / 2 - 1, F - 1}) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%s%.0f %% x %.2f, else x %.2f", out.empty() ? "" : " / ",
                  100.0 * mixture.weight[k], mixture.narrow[k], mixture.wide[k]);
    out += buf;
  }
  return out + " at steps 1 / " + std::to_string(F / 2) + " / " + std::to_string(F);
}

std::vector<std::string> DescribeCalibrationDetails(const ModelCalibration& c) {
  const std::size_t F = std::max(c.feature_scale.size(), c.position_scale.size());
  auto steps = [&](const std::vector<double>& v, const char* what = "position") {
    auto at = [&](std::size_t k) { return k < v.size() ? v[k] : 1.0; };
    char buf[80];
    std::snprintf(buf, sizeof buf, "%s sd x %.2f / %.2f / %.2f", what, at(0), at(F / 2 - 1),
                  at(F - 1));
    return std::string(buf);
  };
  auto bins = [&](const std::vector<std::vector<double>>& factors, const std::string& indent,
                  std::vector<std::string>* out) {
    for (std::size_t b = 0; b < factors.size(); ++b) {
      std::string line = indent + "body activity " + ActivityBinLabel(c, static_cast<int>(b)) +
                         ": " + steps(factors[b]);
      // The bin's feature factors and tails, on the root-applied bins' lines.
      if (indent.empty() && b < c.activity_feature_scale.size())
        line += ", " + steps(c.activity_feature_scale[b], "feature");
      if (indent.empty() && b < c.activity_scale_mixture.size())
        line += ", tails " + DescribeScaleMixture(c.activity_scale_mixture[b]);
      out->push_back(line);
    }
  };
  std::vector<std::string> out;
  if (F == 0) return out;
  bins(c.activity_position_scale, "", &out);
  if (!c.frozen_position_scale.empty()) {
    out.push_back("frozen root: " + steps(c.frozen_position_scale));
    bins(c.frozen_activity_position_scale, "  ", &out);
  }
  if (!c.scale_mixture.empty())
    out.push_back("sample tails: " + DescribeScaleMixture(c.scale_mixture));
  return out;
}

}  // namespace foresight
