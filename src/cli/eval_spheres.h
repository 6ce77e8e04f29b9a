// `foresight eval --protocol spheres`: the coverage of the joint spheres the simulation's regions
// are built from (radius 2.80 sigma_max, safety.md 3.2), per step on the test subjects' windows,
// before and after the model's sphere factors, with the root applied and frozen, per activity bin
// and per joint group (issue 10's sphere target; the hands are what reaches into a workspace).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "foresight/predictor/calibration.h"
#include "foresight/predictor/model_file.h"

namespace foresight::cli {

/// Joints of the simulation's body parts that move alike, for the per-group rows.
struct JointGroup {
  std::string name;
  std::vector<int> joints;  ///< H3.6M ids, each one of sim::PartJoints()
};
/// head and neck, shoulders, elbows, hands, hips, knees, feet.
const std::vector<JointGroup>& SphereJointGroups();

struct SphereCoverageReport {
  std::string model, data, command;
  int num_windows = 0, stride = 0;
  double kappa = 2.80;
  std::vector<int> joints;                   ///< the counted joints (sim::PartJoints())
  CalibrationCoverage raw;                   ///< the model without its sphere factors
  CalibrationCoverage calibrated;            ///< the model as the simulation uses it
  std::vector<std::string> activity_labels;  ///< calibrated.position_by_activity's bins
  double wall_seconds = 0.0;

  /// Calibrated coverage of group g per step, root applied (frozen: the frozen root's).
  std::vector<double> GroupCoverage(const JointGroup& group, bool frozen) const;
};

/// Measures both coverages of model on windows (its calibration's sphere factors removed for
/// `raw`; the feature factors stay, they are part of the forecast).
/// @throws std::invalid_argument if there are no windows
SphereCoverageReport MeasureSphereCoverage(const PredictorModel& model,
                                           const CalibrationWindows& windows);

nlohmann::json SphereCoverageToJson(const SphereCoverageReport& report);
std::string SphereCoverageToMarkdown(const SphereCoverageReport& report);

}  // namespace foresight::cli
