// `foresight eval`: the evaluation protocols P1 and P2 (evaluation.md 6 and 7) with baselines,
// p1g (P1 with the root motion kept, issue 10) and spheres (the simulation's joint spheres per
// step, eval_spheres.h), written into a folder as metrics.json, report.md and PNG plots
// (scripts/plot_eval.py).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "commands.h"
#include "eval_spheres.h"
#include "foresight/predictor/calibration.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/evaluation.h"
#include "foresight/predictor/file_util.h"
#include "foresight/predictor/forecast.h"
#include "foresight/predictor/model_file.h"
#include "foresight/sim/plot_script.h"
#include "window_forecast.h"

namespace foresight::cli {

namespace {

struct EvalCommandOptions {
  std::string model;
  std::string data;
  std::string protocol = "p1";
  std::string out;
  int samples = -1;  // -1: 1000 for P1, 50 for P2
  int stochastic_samples = 50;
  std::uint64_t seed = 0;
  bool no_upsample = false;
  int max_windows = 0;
  int threads = 2;
  int latency_repeats = 1000;
  bool no_plots = false;
};

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s.empty() ? "none" : s;
}

// The plots are extras: metrics.json and report.md are the results, so a missing matplotlib or
// a failing script is reported, never an error.
void MakePlots(const std::filesystem::path& out) {
  const sim::PlotScriptResult plots =
      sim::RunPlotScript("plot_eval.py", out, /*capture_output=*/false);
  if (!plots.written()) {
    std::printf("plots: %s; metrics.json and report.md are written\n", plots.reason.c_str());
  }
}

// The window behind the paper-style figure of sampled skeletons (plot_eval.py skeletons.png):
// S9 walking, 50 coherent samples, in the same predict JSON as `foresight predict --json`.
void WriteSkeletonStrip(const MotionPredictor& predictor, const MotionSet& test,
                        const EvalCommandOptions& o, const std::filesystem::path& out) {
  WindowForecastRequest request;
  request.id = SequenceId{"S9", "walking", 1};
  request.frame = 300;
  request.samples = 50;
  request.seed = o.seed;
  // The recording is in the P1 test set already loaded (25 Hz).
  const int index = test.Find(request.id);
  if (index < 0) {
    std::printf("skeleton figure skipped: %s is not in this copy of the archive\n",
                request.id.ToString().c_str());
    return;
  }
  try {
    const nlohmann::json strip =
        MakeWindowForecastJson(predictor, test.motions[index], request, o.model);
    WriteFileAtomically(out / "skeleton_strip.json", strip.dump() + "\n");
    std::printf("wrote %s (%s frame %d, 50 samples)\n", (out / "skeleton_strip.json").c_str(),
                request.id.ToString().c_str(), request.frame);
  } catch (const InputError& e) {
    std::printf("skeleton figure skipped: %s\n", e.what());
  }
}

// The p1g numbers of one scope (overall or an action) at 0.4 / 1 / 2 s, one line per method
// and step.
void PrintP1gScope(const P1gResult& r, const std::string& scope) {
  bool header = false;
  for (const auto& m : r.methods) {
    const GlobalMetricCurves* c = &m.summary.all;
    if (scope != "overall") {
      const auto it = m.summary.group.find(scope);
      if (it == m.summary.group.end()) return;
      c = &it->second;
    }
    if (!header) {
      std::printf("%s (%d windows)\n%-28s %5s %8s %8s %8s %8s %8s %8s %8s %8s\n", scope.c_str(),
                  c->num_windows, "method", "t [s]", "rootADE", "rootFDE", "rootCov", "rootRad",
                  "MPJPE", "CRPS", "cov95", "radius");
      header = true;
    }
    for (const int k : kP1gReportSteps) {
      if (k > c->mean.root_error.size()) continue;
      const int i = k - 1;
      std::printf("%-28s %5.1f %8.3f %8.3f %8.3f %8.3f %8.3f %8.4f %8.3f %8.3f\n", m.name.c_str(),
                  k / kProtocolFps, c->root_ade[i], c->mean.root_error[i], c->mean.root_covered[i],
                  c->mean.root_radius[i], c->mean.mpjpe[i], c->mean.crps[i], c->mean.coverage[i],
                  c->mean.radius[i]);
    }
  }
}

// The test files this copy of the archive lacks, and those left out on purpose.
void PrintMissingAndExcluded(const MotionSet& test) {
  std::vector<std::string> missing, excluded;
  for (const auto& id : test.missing) missing.push_back(id.ToString());
  for (const auto& id : test.excluded) excluded.push_back(id.ToString());
  std::printf("missing files (%zu): %s\nexcluded: %s\n", missing.size(), Join(missing).c_str(),
              Join(excluded).c_str());
}

// The options every protocol shares, with a progress line; default_samples when --samples is
// not given.
EvaluationOptions MakeEvaluationOptions(const EvalCommandOptions& o, int default_samples) {
  EvaluationOptions options;
  options.num_samples = o.samples > 0 ? o.samples : default_samples;
  options.num_stochastic_samples = std::min(o.stochastic_samples, options.num_samples);
  options.upsample = !o.no_upsample;
  options.seed = o.seed;
  options.num_threads = o.threads;
  options.max_windows = o.max_windows;
  options.progress = [](int done, int total, double left) {
    std::printf("\r  windows %d / %d, about %.0f s left   ", done, total, left);
    if (done == total) std::printf("\n");
    std::fflush(stdout);
  };
  std::string problem;
  if (!options.IsValid(&problem)) throw InputError(problem);
  return options;
}

// --protocol p1g: P1's windows and subjects in the frame of the last observed root pose with the
// root motion kept (evaluation.h, section "P1g").
void RunP1gEvalCommand(const EvalCommandOptions& o, const std::string& command_line) {
  const PredictorModel model = LoadPredictorModel(o.model);
  const auto predictor = std::make_shared<const MotionPredictor>(model);
  const auto root = ResolveDataRoot(o.data);
  const WindowOptions& mw = model.window;

  const EvaluationOptions options = MakeEvaluationOptions(o, 200);

  const MotionSet test_50hz =
      LoadMotions(root, TestSubjects(Protocol::kP1), LoadOptions{.downsample_to_25hz = false});
  const TestWindowSelection selection =
      SelectP1TestWindows(DownsampleMotionSet(test_50hz), WindowOptions{12, 50, 25, true});
  if (mw.num_input_frames != selection.window.num_input_frames ||
      mw.num_output_frames != selection.window.num_output_frames) {
    throw InputError(o.model, 0,
                     "the model forecasts H " + std::to_string(mw.num_input_frames) + " -> F " +
                         std::to_string(mw.num_output_frames) + ", protocol p1g needs H 12 -> F " +
                         "50 (train with --protocol p1)");
  }
  if (model.provenance.protocol != "p1") {
    std::printf("warning: the model was trained for protocol %s, evaluating p1g\n",
                model.provenance.protocol.c_str());
  }
  std::vector<std::string> notes;
  const GlobalMethodList methods = MakeP1gMethods(model, &notes);

  std::printf(
      "model %s: %s, trained on %s (%ld windows); validation: %s; root forecaster: %s\n",
      o.model.c_str(), RepresentationToString(model.norm.representation).c_str(),
      Join(model.provenance.training_subjects).c_str(), model.provenance.num_training_windows,
      model.provenance.validation.empty() ? "none recorded" : model.provenance.validation.c_str(),
      model.root ? "yes" : "no");
  std::printf("protocol p1g on %s: %d windows selected", Join(TestSubjects(Protocol::kP1)).c_str(),
              selection.num_windows());
  if (o.max_windows > 0) std::printf(" (evaluating the first %d)", o.max_windows);
  std::printf("\n");
  PrintMissingAndExcluded(test_50hz);
  std::printf("methods:");
  for (const auto& m : methods) std::printf(" %s", m.name.c_str());
  std::printf("\n");
  for (const auto& n : notes) std::printf("note: %s\n", n.c_str());
  std::printf(
      "frame: the heading frame of each window's last observed root pose (+y up); body "
      "occupancy from %d coherent samples per window, seed %llu, %d threads; CRPS: Gaussian "
      "closed form from the occupancy's marginal sigma\n",
      options.num_samples, static_cast<unsigned long long>(options.seed), options.num_threads);

  EvaluationRunInfo info;
  info.protocol = "p1g";
  info.model_path = o.model;
  info.data_root = root.string();
  info.command = command_line;
  info.provenance = model.provenance;
  info.representation = RepresentationToString(model.norm.representation);
  info.options = options;

  const std::filesystem::path out(o.out);
  std::filesystem::create_directories(out);
  const P1gResult r = EvaluateP1g(methods, predictor, test_50hz, selection, options);
  std::printf("p1g done in %.1f s over %d windows\n", r.wall_seconds, r.selection.num_windows);
  for (const char* scope : {"overall", "walking", "walkingdog", "walkingtogether"}) {
    PrintP1gScope(r, scope);
  }
  WriteFileAtomically(out / "metrics.json", P1gResultToJson(r, info, notes));
  WriteFileAtomically(out / "report.md", P1gResultToMarkdown(r, info, notes));
  std::printf("wrote %s and %s\n", (out / "metrics.json").c_str(), (out / "report.md").c_str());
  if (!o.no_plots) MakePlots(out);
}

// --protocol spheres: the test subjects' windows every kSphereStride frames, all actions.
constexpr int kSphereStride = 5;

void RunSpheresEvalCommand(const EvalCommandOptions& o, const std::string& command_line) {
  const PredictorModel model = LoadPredictorModel(o.model);
  const auto root = ResolveDataRoot(o.data);
  if (model.provenance.protocol != "p1") {
    std::printf("warning: the model was trained for protocol %s; its test subjects may differ\n",
                model.provenance.protocol.c_str());
  }
  const MotionSet test_50hz =
      LoadMotions(root, TestSubjects(Protocol::kP1), LoadOptions{.downsample_to_25hz = false});
  CalibrationWindows windows = BuildCalibrationWindows(
      test_50hz, model.window.num_input_frames, model.window.num_output_frames, 0.0, kSphereStride);
  std::printf("protocol spheres on %s: %zu windows (every %d frames)",
              Join(TestSubjects(Protocol::kP1)).c_str(), windows.size(), kSphereStride);
  if (o.max_windows > 0 && static_cast<std::size_t>(o.max_windows) < windows.size()) {
    windows.values.resize(o.max_windows);
    windows.X_AH.resize(o.max_windows);
    std::printf(" (measuring the first %d)", o.max_windows);
  }
  std::printf("\n");
  PrintMissingAndExcluded(test_50hz);
  if (windows.size() == 0) throw InputError(root, 0, "no test windows in this copy of the archive");
  SphereCoverageReport report = MeasureSphereCoverage(model, windows);
  report.model = o.model;
  report.data = root.string();
  report.command = command_line;
  report.stride = kSphereStride;
  std::printf("spheres done in %.1f s over %d windows\n", report.wall_seconds, report.num_windows);
  // At 40 ms, 0.4, 1 and 2 s, as far as the model's horizon reaches.
  auto print = [](const char* name, const std::vector<double>& v) {
    std::printf("  %-34s", name);
    for (const auto& [label, k] :
         {std::pair{"40 ms", 1}, {"0.4 s", 10}, {"1 s", 25}, {"2 s", 50}}) {
      if (k <= static_cast<int>(v.size())) std::printf(" %s %.3f ", label, v[k - 1]);
    }
    std::printf("\n");
  };
  print("root applied, no sphere factors", report.raw.position);
  print("root applied, calibrated", report.calibrated.position);
  print("frozen root, no sphere factors", report.raw.position_frozen);
  print("frozen root, calibrated", report.calibrated.position_frozen);
  for (const JointGroup& g : SphereJointGroups()) {
    const std::vector<double> v = report.GroupCoverage(g, true);
    if (!std::isnan(v.front())) print(("frozen root, calibrated, " + g.name).c_str(), v);
  }
  const std::filesystem::path out(o.out);
  std::filesystem::create_directories(out);
  WriteFileAtomically(out / "metrics.json", SphereCoverageToJson(report).dump(1));
  WriteFileAtomically(out / "report.md", SphereCoverageToMarkdown(report));
  std::printf("wrote %s and %s\n", (out / "metrics.json").c_str(), (out / "report.md").c_str());
  if (!o.no_plots) MakePlots(out);
}

void RunEvalCommand(const EvalCommandOptions& o, const std::string& command_line) {
  if (o.protocol == "p1g") {
    RunP1gEvalCommand(o, command_line);
    return;
  }
  if (o.protocol == "spheres") {
    RunSpheresEvalCommand(o, command_line);
    return;
  }
  const Protocol protocol = StringToProtocol(o.protocol);
  const PredictorModel model = LoadPredictorModel(o.model);
  const auto predictor = std::make_shared<const MotionPredictor>(model);
  const auto root = ResolveDataRoot(o.data);
  const WindowOptions& mw = model.window;

  const EvaluationOptions options = MakeEvaluationOptions(o, protocol == Protocol::kP1 ? 1000 : 50);

  const MotionSet test = LoadMotions(root, TestSubjects(protocol));
  TestWindowSelection selection;
  if (protocol == Protocol::kP1) {
    selection = SelectP1TestWindows(test, WindowOptions{12, 50, 25, true});
  } else {
    selection = SelectP2TestWindows(test);
  }
  if (mw.num_input_frames != selection.window.num_input_frames ||
      mw.num_output_frames != selection.window.num_output_frames) {
    throw InputError(o.model, 0,
                     "the model forecasts H " + std::to_string(mw.num_input_frames) + " -> F " +
                         std::to_string(mw.num_output_frames) + ", protocol " + o.protocol +
                         " needs H " + std::to_string(selection.window.num_input_frames) +
                         " -> F " + std::to_string(selection.window.num_output_frames) +
                         " (train with --protocol " + o.protocol + ")");
  }
  if (model.provenance.protocol != o.protocol) {
    std::printf("warning: the model was trained for protocol %s, evaluating %s\n",
                model.provenance.protocol.c_str(), o.protocol.c_str());
  }
  const ForecasterList methods =
      protocol == Protocol::kP1 ? MakeP1Forecasters(predictor) : MakeP2Forecasters(predictor);

  std::printf(
      "model %s: %s, trained on %s (%ld windows); validation: %s\n", o.model.c_str(),
      RepresentationToString(model.norm.representation).c_str(),
      Join(model.provenance.training_subjects).c_str(), model.provenance.num_training_windows,
      model.provenance.validation.empty() ? "none recorded" : model.provenance.validation.c_str());
  std::printf("protocol %s on %s: %d windows selected", o.protocol.c_str(),
              Join(TestSubjects(protocol)).c_str(), selection.num_windows());
  if (o.max_windows > 0) {
    std::printf(" (evaluating the first %d%s)", o.max_windows,
                protocol == Protocol::kP2 ? " per action" : "");
  }
  std::printf("\n");
  PrintMissingAndExcluded(test);
  for (const auto& [action, reason] : selection.skipped_actions) {
    std::printf("skipped action %s: %s\n", action.c_str(), reason.c_str());
  }
  std::printf("methods:");
  for (const auto& m : methods) std::printf(" %s", m->name().c_str());
  std::printf(
      "\nsampling modes: coherent (full F x F covariance) and independent per step "
      "(the paper's); %d samples per window, seed %llu, %d threads\n",
      options.num_samples, static_cast<unsigned long long>(options.seed), options.num_threads);

  EvaluationRunInfo info;
  info.protocol = o.protocol;
  info.model_path = o.model;
  info.data_root = root.string();
  info.command = command_line;
  info.provenance = model.provenance;
  info.representation = RepresentationToString(model.norm.representation);
  info.options = options;
  {
    const WindowRef& ref = selection.windows.at(0);
    const Eigen::MatrixXd past =
        test.motions.at(ref.sequence).values.middleCols(ref.start, mw.num_input_frames);
    info.efficiency = MeasureEfficiency(*predictor, past, o.latency_repeats, 20);
    info.has_efficiency = true;
    std::printf(
        "efficiency: %ld parameters, forecast %.3f ms, 50 samples -> positions %.2f ms, "
        "1000 -> %.1f ms (medians)\n",
        info.efficiency.num_parameters, info.efficiency.forecast_latency_ms,
        info.efficiency.positions_latency_50_ms, info.efficiency.positions_latency_1000_ms);
  }

  const std::filesystem::path out(o.out);
  std::filesystem::create_directories(out);
  std::string json, md;
  if (protocol == Protocol::kP1) {
    const P1Result r = EvaluateP1(methods, test, selection, options);
    json = P1ResultToJson(r, info);
    md = P1ResultToMarkdown(r, info);
    std::printf("P1 done in %.1f s over %d windows\n", r.wall_seconds, r.selection.num_windows);
    std::printf("%-18s %10s %10s %9s %9s %8s %8s %8s %22s\n", "method", "NLL16", "NLL14", "CRPS16",
                "CRPS32", "cov50", "cov80", "cov95", "1s APD/ADE/FDE");
    for (const auto& m : r.methods) {
      const auto& x = m.summary.all.mean;
      const auto& t = x.SelectedTrajectory(options.upsample);
      std::printf("%-18s %10.2f %10.2f %9.4f %9.4f %8.3f %8.3f %8.3f %8.3f/%.3f/%.3f\n",
                  m.name.c_str(), x.kde_nll_sum16.size() ? x.kde_nll_sum16.mean() : NAN,
                  x.kde_nll_sum14.size() ? x.kde_nll_sum14.mean() : NAN, x.crps16.mean(),
                  x.crps32.mean(), x.coverage16.size() ? x.coverage16.col(0).mean() : NAN,
                  x.coverage16.size() ? x.coverage16.col(1).mean() : NAN,
                  x.coverage16.size() ? x.coverage16.col(2).mean() : NAN, t[0].apd, t[0].ade,
                  t[0].fde);
    }
  } else {
    const P2Result r = EvaluateP2(methods, test, selection, options);
    json = P2ResultToJson(r, info);
    md = P2ResultToMarkdown(r, info);
    std::printf("P2 done in %.1f s over %d windows of %zu actions\n", r.wall_seconds,
                r.selection.num_windows, r.selection.actions.size());
    std::printf("%-18s  80 160 320 400 560 720 880 1000 ms\n", "method");
    for (const auto& m : r.methods) {
      std::printf("%-18s", m.name.c_str());
      const Eigen::VectorXd a = MeanAngleErrorSummary::AtReportFrames(m.summary.table_mean);
      for (int i = 0; i < a.size(); ++i) std::printf(" %.2f", a[i]);
      std::printf("\n");
    }
  }
  WriteFileAtomically(out / "metrics.json", json);
  WriteFileAtomically(out / "report.md", md);
  std::printf("wrote %s and %s\n", (out / "metrics.json").c_str(), (out / "report.md").c_str());
  if (protocol == Protocol::kP1) WriteSkeletonStrip(*predictor, test, o, out);
  if (!o.no_plots) MakePlots(out);
}

}  // namespace

void SetupEvalCommand(CLI::App& app) {
  auto o = std::make_shared<EvalCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Evaluate a model on protocol P1 or P2 with baselines: metrics.json, report.md, plots");
  cmd->add_option("--model", o->model, "Model file (foresight train --out)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--data", o->data,
                  "Dataset root (default: $H36M_DIR, else ../shared/data/h3.6m)");
  cmd->add_option("--protocol", o->protocol,
                  "p1 (probabilistic, S9 S11), p1g (P1's windows with the root motion kept: "
                  "zero velocity, constant-velocity and learned root), p2 (MAE, S5) or spheres "
                  "(coverage of the simulation's joint spheres per step on S9 S11, before and "
                  "after the model's sphere factors, root applied and frozen, per activity bin "
                  "and joint group)")
      ->check(CLI::IsMember({"p1", "p1g", "p2", "spheres"}))
      ->capture_default_str();
  cmd->add_option("--out", o->out, "Output folder")->required();
  cmd->add_option("--samples", o->samples,
                  "Samples per window (default 1000 for P1, 50 for P2, 200 for p1g's occupancy)")
      ->check(CLI::Range(2, 100000));
  cmd->add_option("--stochastic-samples", o->stochastic_samples,
                  "First K samples for CRPS and ADE/FDE/APD (P1)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Base seed of the samples")->capture_default_str();
  cmd->add_flag("--no-upsample", o->no_upsample, "ADE/APD at 25 Hz instead of HT's x2 upsampling");
  cmd->add_option("--max-windows", o->max_windows,
                  "Evaluate only the first K windows (P2: per action), for quick runs")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--threads", o->threads, "Threads over windows")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--latency-repeats", o->latency_repeats, "CalcForecast calls for the latency")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_flag("--no-plots", o->no_plots, "Do not run scripts/plot_eval.py");
  cmd->callback([o, cmd]() {
    std::string line = "foresight eval";
    for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
             {"--model", o->model}, {"--protocol", o->protocol}, {"--out", o->out}}) {
      line += " " + name + " " + value;
    }
    (void)cmd;
    RunEvalCommand(*o, line);
  });
}

}  // namespace foresight::cli
