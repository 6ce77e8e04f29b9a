// Implementation of eval_spheres.h.
#include "eval_spheres.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "foresight/predictor/skeleton.h"
#include "foresight/sim/prediction.h"

namespace foresight::cli {

namespace {

// The horizons of the report's columns, as steps (25 Hz): 40 ms, 0.2, 0.4, 1 and 2 s.
constexpr int kReportSteps[] = {1, 5, 10, 25, 50};

// min-max of v's numbers; "-" if none (a group the skeleton fixes: NaN).
std::string Range(const std::vector<double>& v) {
  double lo = 1.0, hi = 0.0;
  for (double x : v) {
    if (std::isnan(x)) continue;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  if (lo > hi) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f-%.3f", lo, hi);
  return buf;
}

std::string Row(const std::string& name, const std::vector<double>& v) {
  std::string s = "| " + name + " |";
  for (int k : kReportSteps) {
    char buf[16];
    if (k <= static_cast<int>(v.size()) && !std::isnan(v[k - 1])) {
      std::snprintf(buf, sizeof buf, " %.3f |", v[k - 1]);
    } else {
      std::snprintf(buf, sizeof buf, " - |");
    }
    s += buf;
  }
  return s + " " + Range(v) + " |\n";
}

}  // namespace

const std::vector<JointGroup>& SphereJointGroups() {
  static const std::vector<JointGroup> groups = {
      {"head and neck", {13, 14}}, {"shoulders", {17, 25}}, {"elbows", {18, 26}},
      {"hands", {19, 27}},         {"hips", {0, 1, 6}},     {"knees", {2, 7}},
      {"feet", {3, 4, 8, 9}}};
  return groups;
}

std::vector<double> SphereCoverageReport::GroupCoverage(const JointGroup& group,
                                                        bool frozen) const {
  const auto& by_joint =
      frozen ? calibrated.position_frozen_by_joint : calibrated.position_by_joint;
  std::vector<double> out;
  for (int j : group.joints) {
    const auto it = std::find(joints.begin(), joints.end(), j);
    if (it == joints.end())
      throw std::invalid_argument("joint " + std::to_string(j) + " of group " + group.name +
                                  " is not counted");
    const std::vector<double>& v = by_joint[it - joints.begin()];
    if (out.empty()) out.assign(v.size(), 0.0);
    for (std::size_t k = 0; k < v.size(); ++k) {
      out[k] += v[k] / static_cast<double>(group.joints.size());
    }
  }
  return out;
}

SphereCoverageReport MeasureSphereCoverage(const PredictorModel& model,
                                           const CalibrationWindows& windows) {
  if (windows.size() == 0) throw std::invalid_argument("no windows to measure the spheres on");
  const auto start = std::chrono::steady_clock::now();
  SphereCoverageReport r;
  CalibrationOptions options;
  options.joints = sim::PartJoints();
  r.joints = options.joints;
  r.kappa = options.kappa;
  r.num_windows = static_cast<int>(windows.size());
  PredictorModel raw = model;
  const ModelCalibration& c = model.calibration;
  raw.calibration = ModelCalibration{};
  raw.calibration.feature_scale = c.feature_scale;
  r.raw = CalcCalibrationCoverage(raw, windows, options);
  r.calibrated = CalcCalibrationCoverage(model, windows, options);
  for (std::size_t b = 0; b < c.activity_position_scale.size(); ++b) {
    r.activity_labels.push_back(ActivityBinLabel(c, static_cast<int>(b)));
  }
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

nlohmann::json SphereCoverageToJson(const SphereCoverageReport& r) {
  nlohmann::json groups = nlohmann::json::object();
  for (const JointGroup& g : SphereJointGroups()) {
    groups[g.name] = {{"joints", g.joints},
                      {"root_applied", r.GroupCoverage(g, false)},
                      {"frozen_root", r.GroupCoverage(g, true)}};
  }
  nlohmann::json bins = nlohmann::json::array();
  for (std::size_t b = 0; b < r.calibrated.position_by_activity.size(); ++b) {
    bins.push_back({{"label", b < r.activity_labels.size() ? r.activity_labels[b] : ""},
                    {"root_applied", r.calibrated.position_by_activity[b]}});
  }
  return {{"configuration",
           {{"protocol", "spheres"},
            {"model", r.model},
            {"data", r.data},
            {"command", r.command},
            {"subjects", {"S9", "S11"}},
            {"stride", r.stride},
            {"kappa", r.kappa},
            {"joints", r.joints}}},
          {"selection", {{"num_windows", r.num_windows}}},
          {"step_seconds", 0.04},
          {"root_applied", {{"raw", r.raw.position}, {"calibrated", r.calibrated.position}}},
          {"frozen_root",
           {{"raw", r.raw.position_frozen}, {"calibrated", r.calibrated.position_frozen}}},
          {"by_activity", bins},
          {"by_joint_group", groups},
          {"wall_seconds", r.wall_seconds}};
}

std::string SphereCoverageToMarkdown(const SphereCoverageReport& r) {
  std::string md = "# Sphere coverage\n\n";
  md += "Command: `" + r.command + "`\n\n";
  md += "Model `" + r.model + "`; " + std::to_string(r.num_windows) +
        " windows of S9 and S11 (every " + std::to_string(r.stride) +
        "th 25 Hz frame, all actions). Share of the true joints inside the sphere of radius " +
        "2.80 sigma_max (safety.md 3.2, without body radii) at each step, over the " +
        std::to_string(r.joints.size()) +
        " joints of the simulation's body parts. \"root applied\": the forecast carried along "
        "the model's root forecast, as a walking person's regions are; \"frozen root\": the body "
        "occupancy in the root's own frame, as a person whose root stays put (root_motion: "
        "false). Target: 0.93-0.97 at every step.\n\n";
  md += "| spheres | 40 ms | 0.2 s | 0.4 s | 1 s | 2 s | all 50 steps |\n";
  md += "| --- | --- | --- | --- | --- | --- | --- |\n";
  md += Row("root applied, no sphere factors", r.raw.position);
  md += Row("root applied, calibrated", r.calibrated.position);
  md += Row("frozen root, no sphere factors", r.raw.position_frozen);
  md += Row("frozen root, calibrated", r.calibrated.position_frozen);
  for (std::size_t b = 0; b < r.calibrated.position_by_activity.size(); ++b) {
    md += Row("root applied, calibrated, body activity " +
                  (b < r.activity_labels.size() ? r.activity_labels[b] : std::to_string(b)),
              r.calibrated.position_by_activity[b]);
  }
  md +=
      "\nPer joint group, calibrated (each the mean of its joints'; \"-\": the skeleton fixes "
      "them in the root's own frame, so a frozen root's hips have nothing to cover and are not "
      "counted above):\n\n";
  md += "| joints | spheres | 40 ms | 0.2 s | 0.4 s | 1 s | 2 s | all 50 steps |\n";
  md += "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const JointGroup& g : SphereJointGroups()) {
    md += "| " + g.name + " " + Row("root applied", r.GroupCoverage(g, false));
    md += "| " + g.name + " " + Row("frozen root", r.GroupCoverage(g, true));
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "\nMeasured in %.1f s.\n", r.wall_seconds);
  return md + buf;
}

}  // namespace foresight::cli
