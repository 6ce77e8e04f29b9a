// What a model file holds, as one JSON object: `foresight info --model FILE --json` prints it and
// the Python module's Predictor.info() returns it as a dict.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "foresight/predictor/model_file.h"

namespace foresight {

/// The model's configuration (representation, groups, H, F, L, M, kernel), its size (parameters
/// as GPyTorch counts them, stored doubles), provenance (protocol, training subjects, files and
/// windows, validation, epochs, seed, command), its root forecaster ("root": null without one)
/// and calibration. `path` is only recorded ("model").
nlohmann::json MakeModelInfoJson(const PredictorModel& model, const std::string& path);

/// The scale mixture at steps 1, F / 2 and F, like "70 % x 0.55, else x 1.60 / ... at steps 1 /
/// 25 / 50", or "none".
std::string DescribeScaleMixture(const ScaleMixture& mixture);

/// The calibration's factors beyond the pooled ones, one line each at steps 1, F / 2 and F, for
/// the commands to print under their own prefix: per activity bin ("body activity < 0.26 m/s:
/// position sd x 0.79 / 1.05 / 1.07"), the frozen root's pooled and (indented) per-bin factors,
/// and the sample tails.
std::vector<std::string> DescribeCalibrationDetails(const ModelCalibration& calibration);

}  // namespace foresight
