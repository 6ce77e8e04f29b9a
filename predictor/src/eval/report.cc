// metrics.json and report.md of the evaluation runs.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "foresight/predictor/evaluation.h"

namespace foresight {

namespace {

using nlohmann::json;

// Non-finite numbers become null in JSON (nlohmann writes them as null anyway); keep it explicit.
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json Curve(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(Num(v[i]));
  return a;
}

std::string Fmt(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string LevelKey(double level) { return std::to_string(static_cast<int>(level * 100 + 0.5)); }

json MeansToJson(const ProbabilisticMetricsMeans& means, const ProbabilisticMetricsOptions& o) {
  const ProbabilisticWindowMetrics& m = means.mean;
  json j;
  j["num_windows"] = means.num_windows;
  if (m.kde_nll_sum16.size() > 0) {
    j["kde_nll"] = {{"sum16", Curve(m.kde_nll_sum16)},
                    {"sum14", Curve(m.kde_nll_sum14)},
                    {"mean16", Num(m.kde_nll_sum16.mean())},
                    {"mean14", Num(m.kde_nll_sum14.mean())},
                    {"num_clipped", m.num_kde_nll_clipped}};
  }
  if (m.crps16.size() > 0) {
    j["crps"] = {{"joints16", Curve(m.crps16)},    {"joints14", Curve(m.crps14)},
                 {"joints32", Curve(m.crps32)},    {"mean16", Num(m.crps16.mean())},
                 {"mean14", Num(m.crps14.mean())}, {"mean32", Num(m.crps32.mean())}};
  }
  if (m.coverage16.size() > 0) {
    json c;
    for (std::size_t l = 0; l < o.coverage_levels.size(); ++l) {
      const std::string key = LevelKey(o.coverage_levels[l]);
      const Eigen::VectorXd c16 = m.coverage16.col(l), c14 = m.coverage14.col(l);
      c[key] = {{"level", o.coverage_levels[l]},
                {"joints16", Curve(c16)},
                {"joints14", Curve(c14)},
                {"mean16", Num(c16.mean())},
                {"mean14", Num(c14.mean())},
                {"final16", Num(c16[c16.size() - 1])},
                {"final14", Num(c14[c14.size() - 1])}};
    }
    j["coverage"] = c;
  }
  if (!m.trajectory.empty()) {
    json t;
    for (std::size_t h = 0; h < o.horizons_frames.size(); ++h) {
      const TrajectoryMetrics& raw = m.trajectory[h];
      const TrajectoryMetrics& up = m.trajectory_upsampled[h];
      t[Fmt(o.horizons_frames[h] / kProtocolFps, 2) + "s"] = {
          {"frames", o.horizons_frames[h]},
          {"raw", {{"ade", Num(raw.ade)}, {"fde", Num(raw.fde)}, {"apd", Num(raw.apd)}}},
          {"upsampled", {{"ade", Num(up.ade)}, {"fde", Num(up.fde)}, {"apd", Num(up.apd)}}}};
    }
    j["trajectory"] = t;
  }
  return j;
}

json SelectionToJson(const SelectionInfo& s) {
  return {{"num_windows", s.num_windows},
          {"num_windows_selected", s.num_windows_selected},
          {"missing_files", s.missing_files},
          {"excluded_files", s.excluded_files},
          {"actions", s.actions},
          {"skipped_actions", s.skipped_actions},
          {"num_input_frames", s.num_input_frames},
          {"num_output_frames", s.num_output_frames},
          {"stride", s.stride}};
}

json InfoToJson(const EvaluationRunInfo& info) {
  const EvaluationOptions& o = info.options;
  json j;
  j["protocol"] = info.protocol;
  j["model"] = info.model_path;
  j["data_root"] = info.data_root;
  j["command"] = info.command;
  j["representation"] = info.representation;
  j["fps"] = kProtocolFps;
  j["num_samples"] = o.num_samples;
  j["num_stochastic_samples"] = o.num_stochastic_samples;
  j["upsample"] = o.upsample;
  j["seed"] = o.seed;
  j["num_threads"] = o.num_threads;
  j["max_windows"] = o.max_windows;
  j["sample_batch"] = o.sample_batch;
  const ModelProvenance& p = info.provenance;
  j["model_provenance"] = {{"protocol", p.protocol},
                           {"training_subjects", p.training_subjects},
                           {"num_training_files", p.training_files.size()},
                           {"num_training_windows", p.num_training_windows},
                           {"validation", p.validation},
                           {"seed", p.seed},
                           {"epochs", p.epochs},
                           {"best_epoch", p.best_epoch},
                           {"best_val_nll", Num(p.best_val_nll)},
                           {"train_seconds", Num(p.train_seconds)},
                           {"command", p.command}};
  j["conventions"] =
      "positions p_HJ [m] of the 16 kept joints, root rotation identity, fixed bone lengths; "
      "KDE NLL Scott bandwidth, jitter 1e-14, clip 20, summed over joints (sum16; sum14 without "
      "the hips); CRPS per coordinate, standard estimator (joints32 = zero-filled paper form); "
      "coverage of central per-coordinate intervals; ADE/FDE best of K, APD mean pairwise; MAE "
      "wrapped intrinsic ZYX Euler [rad]";
  return j;
}

json EfficiencyToJson(const EvaluationRunInfo& info) {
  if (!info.has_efficiency) return nullptr;
  const EfficiencyNumbers& e = info.efficiency;
  return {{"num_parameters", e.num_parameters},
          {"num_parameters_gpytorch", e.num_parameters_gpytorch},
          {"forecast_latency_ms_median", Num(e.forecast_latency_ms)},
          {"forecast_repeats", e.forecast_repeats},
          {"positions_latency_50_samples_ms_median", Num(e.positions_latency_50_ms)},
          {"positions_latency_1000_samples_ms_median", Num(e.positions_latency_1000_ms)},
          {"positions_repeats", e.positions_repeats}};
}

// The metric options EvaluateP1 used for a method (horizons and levels only matter here).
ProbabilisticMetricsOptions ReportOptions(const SelectionInfo& s) {
  ProbabilisticMetricsOptions o;
  o.horizons_frames.clear();
  for (const int h : {25, 50}) {
    if (h <= s.num_output_frames) o.horizons_frames.push_back(h);
  }
  if (o.horizons_frames.empty()) o.horizons_frames.push_back(s.num_output_frames);
  return o;
}

void WriteSelection(std::ostringstream& md, const SelectionInfo& s, const EvaluationRunInfo& info) {
  md << "- Windows: " << s.num_windows << " evaluated of " << s.num_windows_selected
     << " selected (H " << s.num_input_frames << ", F " << s.num_output_frames;
  if (info.protocol != "p2") md << ", stride " << s.stride;
  md << ", 25 Hz)\n";
  md << "- Missing files (" << s.missing_files.size() << "):";
  for (const auto& f : s.missing_files) md << " " << f;
  md << "\n- Excluded on purpose:";
  for (const auto& f : s.excluded_files) md << " " << f;
  if (!s.skipped_actions.empty()) {
    md << "\n- Actions that cannot be evaluated:";
    for (const auto& a : s.skipped_actions) md << " " << a << ";";
  }
  md << "\n- Model: `" << info.model_path << "` (" << info.representation << ", trained on";
  for (const auto& subj : info.provenance.training_subjects) md << " " << subj;
  md << "; validation: "
     << (info.provenance.validation.empty() ? "none recorded" : info.provenance.validation)
     << ")\n";
  if (info.protocol == "p1g") {
    md << "- Body occupancy: CalcOccupancy of " << info.options.num_samples
       << " coherent samples per window (the simulation's count), seed " << info.options.seed
       << "; the same occupancy for every GP-body method\n";
    return;
  }
  md << "- Samples: " << info.options.num_samples << " per window";
  if (info.protocol == "p1") {
    md << " (KDE NLL, coverage), the first " << info.options.num_stochastic_samples
       << " for CRPS and ADE/FDE/APD; upsampling " << (info.options.upsample ? "on" : "off");
  }
  md << "; seed " << info.options.seed << "; sampling modes: coherent (ours) and independent "
     << "(the paper's)\n";
  if (info.has_efficiency) {
    const EfficiencyNumbers& e = info.efficiency;
    md << "- Efficiency: " << e.num_parameters_gpytorch << " parameters (GPyTorch count; "
       << e.num_parameters << " stored); forecast " << Fmt(e.forecast_latency_ms, 3)
       << " ms (median of " << e.forecast_repeats << "); samples to positions "
       << Fmt(e.positions_latency_50_ms, 2) << " ms for 50, " << Fmt(e.positions_latency_1000_ms, 1)
       << " ms for 1000 (median of " << e.positions_repeats << ")\n";
  }
}

// ---------------------------------------------------------------------------------------------
// p1g

constexpr const char* kP1gConventions =
    "positions p_LJ [m] in frame L, the heading frame of the window's last observed root pose "
    "(archive axes: +y up, +z the person's heading at the last observed frame, +x lateral); truth "
    "= body FK (root rotation identity) placed by the integrated root (heading and horizontal "
    "position, root_trajectory.h) of each future 25 Hz frame (50 Hz frame 2 s); root = joint 0, "
    "errors horizontal; joints = the 16 kept ones; CRPS per coordinate, Gaussian closed form "
    "from the occupancy's mean and marginal sigma (|error| for zero velocity); coverage95 = "
    "fraction of true joints inside the sphere of radius 2.80 max-axis sigma around the mean "
    "(the simulation's regions), coverage95_axis = per coordinate |error| <= 1.96 sigma; radius "
    "= mean sphere radius";

// The p1g means at one step (1-based) as JSON.
json P1gAtStep(const GlobalMetricCurves& c, int k) {
  const GlobalWindowMetrics& m = c.mean;
  const int i = k - 1;
  return {{"step", k},
          {"t", k / kProtocolFps},
          {"root_ade", Num(c.root_ade[i])},
          {"root_fde", Num(m.root_error[i])},
          {"root_coverage95", Num(m.root_covered[i])},
          {"root_radius", Num(m.root_radius[i])},
          {"mpjpe", Num(m.mpjpe[i])},
          {"crps", Num(m.crps[i])},
          {"coverage95", Num(m.coverage[i])},
          {"coverage95_axis", Num(m.coverage_axis[i])},
          {"radius", Num(m.radius[i])}};
}

json P1gCurvesToJson(const GlobalMetricCurves& c) {
  const GlobalWindowMetrics& m = c.mean;
  json j;
  j["num_windows"] = c.num_windows;
  j["curves"] = {{"root_fde", Curve(m.root_error)},
                 {"root_ade", Curve(c.root_ade)},
                 {"root_coverage95", Curve(m.root_covered)},
                 {"root_radius", Curve(m.root_radius)},
                 {"mpjpe", Curve(m.mpjpe)},
                 {"crps", Curve(m.crps)},
                 {"coverage95", Curve(m.coverage)},
                 {"coverage95_axis", Curve(m.coverage_axis)},
                 {"radius", Curve(m.radius)}};
  json at = json::object();
  for (const int k : kP1gReportSteps) {
    if (k <= m.root_error.size()) at[Fmt(k / kProtocolFps, 2) + "s"] = P1gAtStep(c, k);
  }
  j["at"] = at;
  return j;
}

// One markdown table of p1g at the report steps for the methods' curves of one scope.
void WriteP1gTable(std::ostringstream& md, const P1gResult& result, const std::string& scope) {
  md << "| method | t [s] | root ADE [m] | root FDE [m] | root cov95 | root radius [m] | MPJPE [m] "
        "| CRPS [m] | cov95 | cov95 axis | radius [m] |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const P1gMethodResult& r : result.methods) {
    const GlobalMetricCurves* c = &r.summary.all;
    if (scope != "overall") {
      const auto it = r.summary.group.find(scope);
      if (it == r.summary.group.end()) continue;
      c = &it->second;
    }
    const GlobalWindowMetrics& m = c->mean;
    for (const int k : kP1gReportSteps) {
      if (k > m.root_error.size()) continue;
      const int i = k - 1;
      md << "| " << r.name << " | " << Fmt(k / kProtocolFps, 1) << " | " << Fmt(c->root_ade[i], 3)
         << " | " << Fmt(m.root_error[i], 3) << " | " << Fmt(m.root_covered[i], 3) << " | "
         << Fmt(m.root_radius[i], 3) << " | " << Fmt(m.mpjpe[i], 3) << " | " << Fmt(m.crps[i], 4)
         << " | " << Fmt(m.coverage[i], 3) << " | " << Fmt(m.coverage_axis[i], 3) << " | "
         << Fmt(m.radius[i], 3) << " |\n";
    }
  }
  md << "\n";
}

}  // namespace

std::string P1ResultToJson(const P1Result& result, const EvaluationRunInfo& info) {
  const ProbabilisticMetricsOptions o = ReportOptions(result.selection);
  json j;
  j["configuration"] = InfoToJson(info);
  j["selection"] = SelectionToJson(result.selection);
  j["efficiency"] = EfficiencyToJson(info);
  j["wall_seconds"] = result.wall_seconds;
  json methods = json::object();
  json order = json::array();
  for (const P1MethodResult& m : result.methods) {
    json mj;
    mj["description"] = m.description;
    mj["deterministic"] = m.deterministic;
    mj["num_samples"] = m.num_samples;
    mj["overall"] = MeansToJson(m.summary.all, o);
    json per = json::object();
    for (const auto& [action, means] : m.summary.group) per[action] = MeansToJson(means, o);
    mj["per_action"] = per;
    methods[m.name] = mj;
    order.push_back(m.name);
  }
  j["methods"] = methods;
  j["method_order"] = order;
  j["published"] = {{"stochastic_1s",
                     {{"DLow", {{"apd", 5.180}, {"ade", 0.305}, {"fde", 0.419}}},
                      {"Motron", {{"apd", 3.453}, {"ade", 0.252}, {"fde", 0.350}}},
                      {"paper", {{"apd", 3.166}, {"ade", 0.400}, {"fde", 0.447}}}}},
                    {"paper_crps_mean_m", 0.021}};
  return j.dump(1);
}

std::string P2ResultToJson(const P2Result& result, const EvaluationRunInfo& info) {
  json j;
  j["configuration"] = InfoToJson(info);
  j["selection"] = SelectionToJson(result.selection);
  j["efficiency"] = EfficiencyToJson(info);
  j["wall_seconds"] = result.wall_seconds;
  j["report_frames"] = kMaeReportFrames;
  json report_ms = json::array();
  for (const int f : kMaeReportFrames) report_ms.push_back(static_cast<int>(f * 40));
  j["report_ms"] = report_ms;
  json methods = json::object();
  json order = json::array();
  for (const P2MethodResult& m : result.methods) {
    const MeanAngleErrorSummary& s = m.summary;
    json mj;
    mj["description"] = m.description;
    mj["deterministic"] = m.deterministic;
    mj["num_samples"] = m.num_samples;
    const bool table = s.table_mean.size() >= 25;
    mj["overall"] = {
        {"curve", Curve(s.table_mean)},
        {"at_report_frames",
         table ? Curve(MeanAngleErrorSummary::AtReportFrames(s.table_mean)) : json(nullptr)}};
    json per = json::object();
    for (std::size_t a = 0; a < s.actions.size(); ++a) {
      per[s.actions[a]] = {
          {"num_windows", s.num_windows[a]},
          {"curve", Curve(s.action_mean[a])},
          {"at_report_frames",
           table ? Curve(MeanAngleErrorSummary::AtReportFrames(s.action_mean[a])) : json(nullptr)}};
    }
    mj["per_action"] = per;
    methods[m.name] = mj;
    order.push_back(m.name);
  }
  j["methods"] = methods;
  j["method_order"] = order;
  j["published"] = {{"Zero Vel", {0.40, 0.70, 1.11, 1.25, 1.46, 1.63, 1.76, 1.84}},
                    {"Motron", {0.28, 0.51, 0.87, 1.01, 1.22, 1.40, 1.54, 1.63}},
                    {"paper", {0.33, 0.62, 1.02, 1.16, 1.36, 1.50, 1.61, 1.68}}};
  return j.dump(1);
}

std::string P1ResultToMarkdown(const P1Result& result, const EvaluationRunInfo& info) {
  const ProbabilisticMetricsOptions o = ReportOptions(result.selection);
  std::ostringstream md;
  md << "# P1 evaluation: probabilistic and stochastic metrics (S9, S11)\n\n";
  WriteSelection(md, result.selection, info);
  md << "- Wall time: " << Fmt(result.wall_seconds, 1) << " s\n\n";

  md << "## Probabilistic metrics (means over the " << result.selection.num_output_frames
     << " future frames)\n\n";
  md << "| method | KDE NLL 16 | KDE NLL 14 | CRPS 16 [m] | CRPS 32 zero-filled [m] | "
        "cov 50% | cov 80% | cov 95% | cov 95% at last frame |\n";
  md << "|---|---|---|---|---|---|---|---|---|\n";
  for (const P1MethodResult& m : result.methods) {
    const ProbabilisticWindowMetrics& x = m.summary.all.mean;
    md << "| " << m.name << " | ";
    md << (x.kde_nll_sum16.size() ? Fmt(x.kde_nll_sum16.mean(), 2) : "-") << " | ";
    md << (x.kde_nll_sum14.size() ? Fmt(x.kde_nll_sum14.mean(), 2) : "-") << " | ";
    md << (x.crps16.size() ? Fmt(x.crps16.mean(), 4) : "-") << " | ";
    md << (x.crps32.size() ? Fmt(x.crps32.mean(), 4) : "-") << " | ";
    for (int l = 0; l < 3; ++l) {
      md << (x.coverage16.size() ? Fmt(x.coverage16.col(l).mean(), 3) : "-") << " | ";
    }
    md << (x.coverage16.size() ? Fmt(x.coverage16(x.coverage16.rows() - 1, 2), 3) : "-") << " |\n";
  }
  md << "| paper (published) | - | - | - | 0.021 | - | - | - | - |\n\n";

  md << "## Stochastic metrics (best of " << info.options.num_stochastic_samples << "; APD/ADE "
     << (info.options.upsample ? "upsampled x2" : "at 25 Hz") << ", FDE raw) [m]\n\n";
  md << "| method |";
  for (const int h : o.horizons_frames) md << " APD " << Fmt(h / 25.0, 0) << " s | ADE | FDE |";
  md << "\n|---|";
  for (std::size_t h = 0; h < o.horizons_frames.size(); ++h) md << "---|---|---|";
  md << "\n";
  for (const P1MethodResult& m : result.methods) {
    const auto& t = m.summary.all.mean.SelectedTrajectory(info.options.upsample);
    md << "| " << m.name << " |";
    for (const TrajectoryMetrics& x : t) {
      md << " " << Fmt(x.apd, 3) << " | " << Fmt(x.ade, 3) << " | " << Fmt(x.fde, 3) << " |";
    }
    md << "\n";
  }
  const bool has_2s = o.horizons_frames.size() == 2;
  const std::string pad = has_2s ? " - | - | - |" : "";
  md << "| DLow (published) | 5.180 | 0.305 | 0.419 |" << pad << "\n";
  md << "| Motron (published) | 3.453 | 0.252 | 0.350 |" << pad << "\n";
  md << "| the paper (published) | 3.166 | 0.400 | 0.447 |" << pad << "\n\n";

  md << "## Reading\n\n"
     << "- KDE NLL 16 sums the 16 kept joints with the root rotation set to identity, as the "
        "paper's code does: the two hip joints then sit at fixed points in every sample and in "
        "the truth, and the 1e-14 jitter gives each of them about -45.6 per frame, so the "
        "16-joint sum carries about -91 that says nothing about the model. KDE NLL 14 leaves "
        "them out. Neither is comparable with Motron/DLow curves (50 Hz, root delta applied, "
        "per-subject bone lengths; evaluation.md 7.1 items 7 and 8).\n"
     << "- CRPS 16 is per coordinate, standard estimator, on the first "
     << info.options.num_stochastic_samples
     << " samples. The paper's 0.021 m most likely averaged over all 32 joints with static and "
        "site joints counted as 0: our 'CRPS 32 zero-filled' column is that form (evaluation.md "
        "7.2). The paper's own model scored 0.0304 m (16) and 0.0187 m (32) when re-evaluated "
        "with this estimator.\n"
     << "- Coverage uses per-coordinate central intervals of all samples; the hips are always "
        "covered (zero spread and zero error), which raises the 16-joint numbers slightly; "
        "metrics.json has the 14-joint version.\n"
     << "- ADE/FDE/APD: 25 Hz with HT's x2 upsampling for APD and ADE (switch --no-upsample); "
        "APD grows about as sqrt(frames), so the published DLow/Motron values (50 Hz, root "
        "applied, other bone lengths, 5168 windows) are indicative only. Our window count ("
     << result.selection.num_windows
     << ") differs from the paper's because files are missing from this copy.\n"
     << "- Coherent versus independent sampling: the per-step marginals are identical, so "
        "KDE NLL, CRPS and coverage (per frame) differ only by sampling noise; APD and ADE "
        "depend on the temporal correlation of each trajectory.\n"
     << "- Baselines draw one sample: no KDE NLL or coverage; their CRPS is the absolute error.\n"
     << "\n## Plots\n\n![KDE NLL](kde_nll.png) ![CRPS](crps.png) ![coverage](coverage.png) "
        "![ADE](ade.png)\n\n"
        "S9 walking, frame 300, 50 coherent samples (skeleton_strip.json): "
        "![skeletons](skeletons.png)\n";
  return md.str();
}

std::string P1gResultToJson(const P1gResult& result, const EvaluationRunInfo& info,
                            const std::vector<std::string>& notes) {
  json j;
  j["configuration"] = InfoToJson(info);
  j["configuration"]["conventions"] = kP1gConventions;
  j["configuration"]["region_kappa"] = 2.80;
  j["selection"] = SelectionToJson(result.selection);
  j["wall_seconds"] = result.wall_seconds;
  j["notes"] = notes;
  j["report_steps"] = kP1gReportSteps;
  json methods = json::object();
  json order = json::array();
  for (const P1gMethodResult& m : result.methods) {
    json mj;
    mj["description"] = m.description;
    mj["deterministic"] = m.deterministic;
    mj["num_samples"] = m.num_samples;
    mj["overall"] = P1gCurvesToJson(m.summary.all);
    json per = json::object();
    for (const auto& [action, curves] : m.summary.group) per[action] = P1gCurvesToJson(curves);
    mj["per_action"] = per;
    methods[m.name] = mj;
    order.push_back(m.name);
  }
  j["methods"] = methods;
  j["method_order"] = order;
  return j.dump(1);
}

std::string P1gResultToMarkdown(const P1gResult& result, const EvaluationRunInfo& info,
                                const std::vector<std::string>& notes) {
  std::ostringstream md;
  md << "# p1g evaluation: P1's windows with the root motion kept (S9, S11)\n\n";
  WriteSelection(md, result.selection, info);
  md << "- Wall time: " << Fmt(result.wall_seconds, 1) << " s\n";
  md << "- Methods:";
  for (const P1gMethodResult& m : result.methods)
    md << " `" << m.name << "` (" << m.description << ");";
  md << "\n";
  for (const std::string& n : notes) md << "- Note: " << n << "\n";
  md << "\n";
  const std::vector<std::string> scopes = {"overall", "walking", "walkingdog", "walkingtogether"};
  for (const std::string& scope : scopes) {
    int windows = result.methods.empty() ? 0 : result.methods[0].summary.all.num_windows;
    if (scope != "overall") {
      const auto& g = result.methods[0].summary.group;
      const auto it = g.find(scope);
      if (it == g.end()) continue;
      windows = it->second.num_windows;
    }
    md << "## " << scope << " (" << windows << " windows)\n\n";
    WriteP1gTable(md, result, scope);
  }
  md << "## Every action at 1 s and 2 s\n\n";
  md << "| action | windows | method | root FDE 1 s [m] | root FDE 2 s [m] | MPJPE 2 s [m] | "
        "cov95 2 s | radius 2 s [m] | root radius 2 s [m] |\n";
  md << "|---|---|---|---|---|---|---|---|---|\n";
  for (const std::string& action : result.selection.actions) {
    for (const P1gMethodResult& r : result.methods) {
      const auto it = r.summary.group.find(action);
      if (it == r.summary.group.end()) continue;
      const GlobalWindowMetrics& m = it->second.mean;
      const Eigen::Index F = m.root_error.size();
      const Eigen::Index i1 = std::min<Eigen::Index>(25, F) - 1, i2 = F - 1;
      md << "| " << action << " | " << it->second.num_windows << " | " << r.name << " | "
         << Fmt(m.root_error[i1], 3) << " | " << Fmt(m.root_error[i2], 3) << " | "
         << Fmt(m.mpjpe[i2], 3) << " | " << Fmt(m.coverage[i2], 3) << " | " << Fmt(m.radius[i2], 3)
         << " | " << Fmt(m.root_radius[i2], 3) << " |\n";
    }
  }
  md << "\n## Reading\n\n"
     << "- Frame: positions in the heading frame of the last observed root pose (+y up, +z the "
        "heading then); the truth is the body FK placed by the archive's integrated root "
        "(heading and horizontal position; the root's tilt is dropped, as the simulation's "
        "replay does). The archive gives no world placement, so this is the global frame.\n"
     << "- Root ADE/FDE: horizontal distance between the forecast's mean root and the true "
        "root, mean over steps 1..k (ADE) or at step k (FDE). Root cov95 and root radius: the "
        "root joint's sphere (radius 2.80 max-axis sigma).\n"
     << "- MPJPE of the mean over the 16 kept joints. CRPS per coordinate, from the Gaussian "
        "closed form with the occupancy's mean and marginal sigma (the same for every method; "
        "zero velocity has zero spread, so its CRPS is its mean absolute error per "
        "coordinate).\n"
     << "- cov95: fraction of the true kept joints inside the sphere of radius 2.80 max-axis "
        "sigma around the mean (the simulation's region); cov95 axis: per coordinate, "
        "|error| <= 1.96 sigma (the hips' height is exact in every method, root rotation "
        "identity, so 2 of the 48 coordinates always count as covered). radius: the spheres' "
        "mean radius. Zero velocity has radius 0 and so no sphere coverage.\n"
     << "\n## Plots\n\n![p1g](p1g.png)\n";
  return md.str();
}

std::string P2ResultToMarkdown(const P2Result& result, const EvaluationRunInfo& info) {
  std::ostringstream md;
  md << "# P2 evaluation: deterministic mean angle error (S5)\n\n";
  WriteSelection(md, result.selection, info);
  md << "- Wall time: " << Fmt(result.wall_seconds, 1) << " s\n\n";
  md << "## MAE [rad], mean over the " << result.selection.actions.size()
     << " evaluable actions (published rows: 15 actions)\n\n";
  md << "| method | 80 | 160 | 320 | 400 | 560 | 720 | 880 | 1000 |\n";
  md << "|---|---|---|---|---|---|---|---|---|\n";
  auto row = [&](const std::string& name, const std::vector<double>& v) {
    md << "| " << name << " |";
    for (const double x : v) md << " " << Fmt(x, 2) << " |";
    md << "\n";
  };
  auto at = [](const Eigen::VectorXd& curve) {
    std::vector<double> v;
    if (curve.size() < 25) return v;
    const Eigen::VectorXd a = MeanAngleErrorSummary::AtReportFrames(curve);
    return std::vector<double>(a.data(), a.data() + a.size());
  };
  for (const P2MethodResult& m : result.methods) row(m.name, at(m.summary.table_mean));
  row("Zero Vel (published)", {0.40, 0.70, 1.11, 1.25, 1.46, 1.63, 1.76, 1.84});
  row("Motron (published)", {0.28, 0.51, 0.87, 1.01, 1.22, 1.40, 1.54, 1.63});
  row("the paper (published)", {0.33, 0.62, 1.02, 1.16, 1.36, 1.50, 1.61, 1.68});
  md << "\n## Per action\n\n";
  for (const P2MethodResult& m : result.methods) {
    md << "### " << m.name << " (" << m.description << ")\n\n";
    md << "| action | windows | 80 | 160 | 320 | 400 | 560 | 720 | 880 | 1000 |\n";
    md << "|---|---|---|---|---|---|---|---|---|---|\n";
    for (std::size_t a = 0; a < m.summary.actions.size(); ++a) {
      md << "| " << m.summary.actions[a] << " | " << m.summary.num_windows[a] << " |";
      for (const double x : at(m.summary.action_mean[a])) md << " " << Fmt(x, 2) << " |";
      md << "\n";
    }
    md << "\n";
  }
  md << "## Reading\n\n"
     << "- Point prediction: the chordal L2 mean of " << info.options.num_samples
     << " sampled futures per joint and frame, projected onto SO(3); error = L2 norm of the "
        "wrapped intrinsic ZYX Euler differences over joints 1..31 (static joints 0).\n"
     << "- Our mean covers only the evaluable actions (4 of 15 lack an S5 subaction in this "
        "copy), so it is not the paper's 15-action mean: our zero-velocity row should be within "
        "about 0.03 rad of the published one (evaluation.md 7.4 gives 0.40 0.70 1.10 1.23 1.44 "
        "1.60 1.74 1.81 for these 11 actions).\n"
     << "- Constant velocity extrapolates the last two frames in feature space; it overshoots "
        "quickly at long horizons, which is why zero velocity is the usual strong baseline.\n"
     << "\n## Plots\n\n![MAE](mae.png)\n";
  return md.str();
}

}  // namespace foresight
