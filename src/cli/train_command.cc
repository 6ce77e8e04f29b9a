// `foresight train`: trains the batched GP predictor on Human3.6M and writes a model file.
//
//   foresight train --protocol p1 --out models/p1_6d.fsgp            # the paper's setting
//   foresight train --subjects S1 --actions walking --epochs 2 --out /tmp/m.fsgp   # a slice
//
// Ctrl-C or SIGTERM stops training at once with exit code 130 / 143 and no file under --out.
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <limits>
#include <memory>
#include <set>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "command_line.h"
#include "commands.h"
#include "foresight/predictor/calibration.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/model_info.h"
#include "foresight/predictor/root_forecast.h"
#include "foresight/predictor/train.h"
#include "foresight/predictor/training_data.h"
#include "foresight/sim/prediction.h"
#include "stop_signals.h"

namespace foresight::cli {

namespace {

// The model's temporary file (file_util.h), for the signal handler: a fixed buffer, since the
// handler may only make async-signal-safe calls.
char g_model_temporary[4096] = "";

// SIGINT / SIGTERM: training cannot resume halfway, so stop at once. The model is written only at
// the end, through its temporary file, so removing that leaves nothing under the final name.
void OnTrainStopSignal(int signal) {
  if (g_model_temporary[0] != '\0') ::unlink(g_model_temporary);
  static const char kMessage[] = "\ntrain: interrupted; no model file written\n";
  [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
  ::_exit(StopExitCode(signal));
}

struct TrainCommandOptions {
  std::string data;
  std::string protocol = "p1";
  std::string representation = "6d";
  std::vector<std::string> subjects;  // empty: the protocol's training subjects
  std::vector<std::string> actions;   // empty: all
  std::string val_from = "test";
  int val_stride = 100;
  std::string out;
  std::string kernel = "matern32";
  bool no_linear = false;
  bool per_latent_inducing = false;
  std::string noise = "shared";
  int noise_rank = 24;
  int num_inducing = 25;
  int num_latents = 3;
  bool quiet = false;
  bool no_root = false;
  bool no_calibration = false;
  bool no_scale_mixture = false;
  bool position_bins_only = false;
  int activity_bins = 5;
  std::vector<std::string> calibrate_on;
  std::vector<std::string> calibration_body;
  std::string body_from;
  int root_epochs = 20;
  bool no_root_speed_bins = false;
  TrainOptions train;
  std::string command_line;
};

// Held-out root displacement error at 1 s and 2 s: the learned forecaster against today's
// constant-velocity model (velocity over the last 5 intervals, straight on).
void PrintRootComparison(const RootForecaster& forecaster, const RootWindowSet& val) {
  const int H = forecaster.num_past_poses(), F = forecaster.num_steps();
  const int n = forecaster.model().velocity_window;
  const double dt = forecaster.model().pose_dt;
  double learned[2] = {0, 0}, cv[2] = {0, 0};
  const int steps[2] = {std::min(F, 25), F};
  for (const auto& path : val.paths) {
    const Forecast f = forecaster.CalcForecastFromPath(path);
    const Eigen::Vector2d v = -path.col(H - 1 - n).head<2>() / (n * dt);
    for (int i = 0; i < 2; ++i) {
      const int k = steps[i];
      const Eigen::Vector2d truth = path.col(H - 1 + k).head<2>();
      learned[i] += (truth - f.mean.row(k - 1).head<2>().transpose()).norm();
      cv[i] += (truth - v * (k * dt)).norm();
    }
  }
  const double N = static_cast<double>(val.size());
  std::printf(
      "train: root held-out FDE at %.2f s / %.2f s: learned %.3f / %.3f m, constant "
      "velocity %.3f / %.3f m (%zu windows)\n",
      steps[0] * dt, steps[1] * dt, learned[0] / N, learned[1] / N, cv[0] / N, cv[1] / N,
      val.size());
}

// The training subjects' sequences at 50 Hz (the root increments are per 50 Hz frame), only the
// requested actions: what the root forecaster and the calibration are fitted on.
MotionSet Load50HzTrainingSet(const std::filesystem::path& root, const TrainingDataRequest& request,
                              const std::vector<std::string>& subjects) {
  LoadOptions load;
  load.downsample_to_25hz = false;
  return LoadMotionsOfActions(root, subjects, request.actions, load);
}

// The sequences of `set` whose subject is one of `subjects`, in set's order (the order a load of
// those subjects gives, when they are listed in set's order).
MotionSet SubjectsOf(const MotionSet& set, const std::vector<std::string>& subjects) {
  auto kept = [&](const SequenceId& id) {
    return std::find(subjects.begin(), subjects.end(), id.subject) != subjects.end();
  };
  MotionSet out;
  for (int i = 0; i < set.num_sequences(); ++i) {
    if (!kept(set.motions[i].id)) continue;
    out.motions.push_back(set.motions[i]);
    out.file_num_frames.push_back(set.file_num_frames[i]);
  }
  std::copy_if(set.missing.begin(), set.missing.end(), std::back_inserter(out.missing), kept);
  std::copy_if(set.excluded.begin(), set.excluded.end(), std::back_inserter(out.excluded), kept);
  return out;
}

// The learned root forecaster on the same subjects and actions, its windows from the 50 Hz
// files (the root increments are per 50 Hz frame); validation on the held-out tails.
void TrainRoot(const TrainCommandOptions& o, const MotionSet& set,
               const TrainingDataRequest& request, const WindowOptions& window,
               PredictorModel* model) {
  const int H = window.num_input_frames, F = window.num_output_frames;
  const double cut = 1.0 - request.val_fraction;
  RootWindowSet train = BuildRootWindows(set, H, F, 1, 0.0, cut);
  RootWindowSet val = BuildRootWindows(set, H, F, 5, cut, 1.0);
  const std::size_t glitches = DropHeadingGlitches(&train) + DropHeadingGlitches(&val);
  if (!o.quiet) {
    std::printf(
        "train: root: %zu training windows, %zu validation windows (held-out tails, every "
        "5th frame); %zu with a heading glitch left out\n",
        train.size(), val.size(), glitches);
    std::fflush(stdout);
  }
  RootTrainOptions ro;
  ro.train = o.train;
  ro.train.max_epochs = o.root_epochs;
  if (o.no_root_speed_bins) ro.noise_speed_edges.clear();
  ro.num_inducing = o.num_inducing;
  ro.num_latents = o.num_latents;
  std::function<void(const EpochReport&)> progress;
  if (!o.quiet) {
    progress = [](const EpochReport& r) {
      std::printf("root %s\n", r.BriefReport().c_str());
      std::fflush(stdout);
    };
  }
  RootTrainResult result = TrainRootModel(ro, train, val, H, F, progress);
  if (!o.quiet) std::printf("root %s\n", result.summary.BriefReport().c_str());
  if (result.summary.status == TrainStatus::kFailed) {
    throw std::runtime_error("root training failed: " + result.summary.message);
  }
  model->root = std::move(result.model);
  if (!o.quiet && val.size() > 0) PrintRootComparison(RootForecaster(*model->root), val);
}

// --noise low_rank: the correlated noise fitted to a body trained with per-step noise, and the
// validation NLL before and after.
void FitNoise(const TrainCommandOptions& o, const PreparedTrainingData& prepared, int threads,
              GpParameters* params) {
  const auto start = std::chrono::steady_clock::now();
  const bool validate = prepared.val.num_windows() > 0;
  const double before = validate ? CalcMeanNll(*params, prepared.val, threads)
                                 : std::numeric_limits<double>::quiet_NaN();
  *params = FitLowRankNoise(*params, prepared.train, o.noise_rank, threads);
  if (o.quiet) return;
  std::printf("train: low-rank noise (rank %d) fitted on %ld windows in %.1f s", o.noise_rank,
              static_cast<long>(prepared.train.num_windows()),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  if (validate) {
    std::printf("; val nll %.5f (per-step noise: %.5f)",
                CalcMeanNll(*params, prepared.val, threads), before);
  }
  std::printf("\n");
  std::fflush(stdout);
}

// The body model: the batched GP on the protocol's training windows, with its provenance.
PredictorModel TrainBody(const TrainCommandOptions& o, const GpConfig& config, TrainOptions train,
                         const std::filesystem::path& root, const TrainingDataRequest& request,
                         const WindowOptions& window) {
  const Protocol protocol = request.protocol;
  const Representation rep = request.representation;
  const PreparedTrainingData prepared = PrepareTrainingData(root, request);
  if (!o.quiet) {
    std::printf("train: %s, %s, %d groups, %ld training windows from %zu sequences (%s)\n",
                ProtocolToString(protocol).c_str(), RepresentationToString(rep).c_str(),
                prepared.norm.num_groups(), static_cast<long>(prepared.train.num_windows()),
                prepared.training_files.size(), JoinStrings(prepared.training_subjects).c_str());
    std::printf("train: validation on %s: %ld windows\n", prepared.validation.c_str(),
                static_cast<long>(prepared.val.num_windows()));
    if (!prepared.missing.empty()) {
      std::printf("train: %zu training files absent from this copy of the archive\n",
                  prepared.missing.size());
    }
    std::fflush(stdout);
  }

  PredictorModel model;
  model.norm = prepared.norm;
  model.window = window;
  model.params = GpParameters(config, prepared.norm.num_groups());
  InitializeGpParameters(train, prepared.train, &model.params);
  std::vector<std::int64_t> val_windows(prepared.val.num_windows());
  for (std::size_t i = 0; i < val_windows.size(); ++i)
    val_windows[i] = static_cast<std::int64_t>(i);
  if (!val_windows.empty()) {
    train.validation_nll = [&](const GpParameters& p) {
      return CalcMeanNll(p, prepared.val, val_windows, train.num_threads);
    };
  }
  if (!o.quiet) {
    train.progress = [](const EpochReport& r) {
      std::printf("%s\n", r.BriefReport().c_str());
      std::fflush(stdout);
    };
  }
  const TrainSummary summary = Train(train, prepared.train, &model.params);
  if (!o.quiet) std::printf("%s\n", summary.BriefReport().c_str());
  if (summary.status == TrainStatus::kFailed) {
    throw std::runtime_error("training failed: " + summary.message);
  }
  if (o.noise == "low_rank") FitNoise(o, prepared, train.num_threads, &model.params);

  model.provenance.protocol = ProtocolToString(protocol);
  model.provenance.training_subjects = prepared.training_subjects;
  model.provenance.training_files = prepared.training_files;
  model.provenance.num_training_windows = static_cast<long>(prepared.train.num_windows());
  model.provenance.validation = prepared.validation;
  model.provenance.seed = o.train.seed;
  model.provenance.epochs = summary.epochs;
  model.provenance.best_epoch = summary.best_epoch;
  model.provenance.best_val_nll = summary.best_val_nll;
  model.provenance.train_seconds = summary.seconds;
  model.provenance.command = o.command_line;
  return model;
}

// Fits the calibration of `fit` (a model, or its counterpart trained without the windows'
// subject) on windows and stores it in *model, with the joints and the sphere multiplier of the
// simulation's regions.
void FitCalibration(const TrainCommandOptions& o, std::span<const CalibrationFold> folds,
                    bool widen_only, const std::string& fitted_on, PredictorModel* model) {
  CalibrationOptions options;
  options.joints = sim::PartJoints();
  options.seed = o.train.seed;
  options.activity_bins = o.activity_bins;
  options.widen_only = widen_only;
  options.scale_mixture = !o.no_scale_mixture;
  options.activity_features = !o.position_bins_only;
  const auto start = std::chrono::steady_clock::now();
  model->calibration = FitModelCalibration(folds, options);
  std::size_t num_windows = 0;
  for (const CalibrationFold& fold : folds) num_windows += fold.windows->size();
  model->calibration.fitted_on = fitted_on;
  if (o.quiet) return;
  const auto& c = model->calibration;
  const int F = static_cast<int>(c.feature_scale.size());
  std::printf(
      "train: calibrated on %zu windows in %.1f s: feature sd x %.2f / %.2f / %.2f, position sd "
      "x %.2f / %.2f / %.2f at steps 1 / %d / %d\n",
      num_windows, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
      c.feature_scale[0], c.feature_scale[F / 2 - 1], c.feature_scale[F - 1], c.position_scale[0],
      c.position_scale[F / 2 - 1], c.position_scale[F - 1], F / 2, F);
  for (const std::string& line : DescribeCalibrationDetails(c)) {
    std::printf("train:   %s\n", line.c_str());
  }
  std::fflush(stdout);
}

// Per-step calibration on the held-out tails of the training sequences (calibration.h). The
// tails come from the subjects the body was trained on, so they are easier than a new person:
// the factors only widen (CalibrationOptions::widen_only).
void CalibrateOnTails(const TrainCommandOptions& o, const MotionSet& set,
                      const TrainingDataRequest& request, PredictorModel* model) {
  const CalibrationWindows windows =
      BuildCalibrationWindows(set, model->window.num_input_frames, model->window.num_output_frames,
                              1.0 - request.val_fraction, 5);
  if (windows.size() == 0) {
    if (!o.quiet) std::printf("train: no held-out windows to calibrate on; not calibrated\n");
    return;
  }
  const CalibrationFold fold{model, &windows};
  FitCalibration(o, std::span<const CalibrationFold>(&fold, 1), true,
                 std::to_string(windows.size()) + " windows of the held-out last " +
                     std::to_string(static_cast<int>(100 * request.val_fraction)) +
                     " % of the training sequences, every 5th frame; the 17 joints of the body "
                     "parts",
                 model);
}

// Cross-conformal calibration across people: for each subject of --calibrate-on, a body (and
// root) trained without that subject forecasts that subject's sequences; the factors fitted on
// all of them pooled stand in for the model's on a person it has not seen. Both sides of 1 are
// kept: the windows are as new to their bodies as the test subjects are to the model.
// `set` is the training subjects' 50 Hz sequences (Load50HzTrainingSet), read once for every fold.
void CalibrateOnHeldOutSubjects(const TrainCommandOptions& o, const GpConfig& config,
                                const TrainOptions& train, const std::filesystem::path& root,
                                const TrainingDataRequest& request, const WindowOptions& window,
                                const MotionSet& set, PredictorModel* model) {
  const std::vector<std::string>& subjects = model->provenance.training_subjects;
  auto without = [&](const std::string& subject) {
    std::vector<std::string> others;
    for (const std::string& s : subjects) {
      if (s != subject) others.push_back(s);
    }
    return others;
  };
  // Everything checked before anything is trained.
  for (const std::string& subject : o.calibrate_on) {
    if (std::find(subjects.begin(), subjects.end(), subject) == subjects.end()) {
      throw InputError("--calibrate-on " + subject + " is not one of the training subjects (" +
                       JoinStrings(subjects) + ")");
    }
    if (std::count(o.calibrate_on.begin(), o.calibrate_on.end(), subject) > 1) {
      throw InputError("--calibrate-on names " + subject + " twice");
    }
  }
  std::vector<PredictorModel> bodies;
  std::vector<int> body_of(o.calibrate_on.size(), -1);  // index into bodies, per subject
  for (std::size_t b = 0; b < o.calibration_body.size(); ++b) {
    bodies.push_back(LoadPredictorModel(o.calibration_body[b]));
    bool matched = false;
    for (std::size_t i = 0; i < o.calibrate_on.size(); ++i) {
      if (bodies[b].provenance.training_subjects == without(o.calibrate_on[i])) {
        body_of[i] = static_cast<int>(b);
        matched = true;
      }
    }
    if (!matched) {
      throw InputError(o.calibration_body[b], 0,
                       "was trained on " + JoinStrings(bodies[b].provenance.training_subjects) +
                           ", which is not the training subjects (" + JoinStrings(subjects) +
                           ") less one subject of --calibrate-on " +
                           JoinStrings(o.calibrate_on, ","));
    }
  }
  std::vector<PredictorModel> held(o.calibrate_on.size());
  std::vector<CalibrationWindows> windows(o.calibrate_on.size());
  std::vector<std::string> descriptions;
  for (std::size_t i = 0; i < o.calibrate_on.size(); ++i) {
    const std::string& subject = o.calibrate_on[i];
    const std::vector<std::string> others = without(subject);
    // The body trained without this subject: one of --calibration-body, else trained here.
    const int found = body_of[i];
    if (found >= 0) {
      held[i] = std::move(bodies[found]);
      if (!o.quiet) {
        std::printf("train: calibration body without %s from %s\n", subject.c_str(),
                    o.calibration_body[found].c_str());
      }
    } else {
      if (!o.quiet) {
        std::printf("train: calibration body: the same model without %s (%s)\n", subject.c_str(),
                    JoinStrings(others).c_str());
        std::fflush(stdout);
      }
      TrainingDataRequest without = request;
      without.subjects = others;
      held[i] = TrainBody(o, config, train, root, without, window);
    }
    if (model->root.has_value() && !held[i].root.has_value()) {
      TrainRoot(o, SubjectsOf(set, others), request, window, &held[i]);
    }
    if (!model->root.has_value()) held[i].root.reset();
    windows[i] = BuildCalibrationWindows(SubjectsOf(set, {subject}), window.num_input_frames,
                                         window.num_output_frames, 0.0, 5);
    if (windows[i].size() == 0) {
      throw InputError("--calibrate-on " + subject + ": no windows in its sequences");
    }
    descriptions.push_back(std::to_string(windows[i].size()) + " windows of " + subject);
  }
  std::vector<CalibrationFold> folds;
  for (std::size_t i = 0; i < held.size(); ++i) folds.push_back({&held[i], &windows[i]});
  const std::string fitted_on =
      o.calibrate_on.size() == 1
          ? descriptions[0] + " (every 5th frame), forecast by a body and root trained without " +
                o.calibrate_on[0] + " (" + JoinStrings(without(o.calibrate_on[0])) +
                "); the 17 joints of the body parts"
          : JoinStrings(descriptions, ", ") +
                " (every 5th frame), each forecast by a body and root trained without that "
                "subject; the 17 joints of the body parts";
  FitCalibration(o, folds, false, fitted_on, model);
}

void RunTrainCommand(const TrainCommandOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const std::string temporary = AtomicTemporaryPath(o.out).string();
  if (temporary.size() < sizeof g_model_temporary) {
    std::memcpy(g_model_temporary, temporary.c_str(), temporary.size() + 1);
  }
  const ScopedStopSignals stop_signals(OnTrainStopSignal);
  const Protocol protocol = StringToProtocol(o.protocol);
  const Representation rep = StringToRepresentation(o.representation);
  GpConfig config;
  const WindowOptions window = DefaultWindowOptions(protocol);
  config.input_size = window.num_input_frames;
  config.output_size = window.num_output_frames;
  config.num_inducing = o.num_inducing;
  config.num_latents = o.num_latents;
  config.linear_term = !o.no_linear;
  config.shared_inducing = !o.per_latent_inducing;
  config.shared_noise = o.noise == "shared";
  // low_rank trains the body with per-step noise and fits U after it (TrainBody);
  // low_rank_joint trains U with the body.
  config.noise_rank = o.noise == "low_rank_joint" ? o.noise_rank : 0;
  if (!StringToGpKernel(o.kernel, &config.kernel)) {
    throw InputError("--kernel '" + o.kernel + "' is not one of matern32, matern52, rbf");
  }
  TrainOptions train = o.train;
  // Short runs (tests, slices) keep a warm-up shorter than the run itself.
  train.warmup_epochs = std::min(train.warmup_epochs, train.max_epochs - 1);
  std::string error;
  if (!config.IsValid(&error)) throw InputError(error);
  if (!train.IsValid(&error)) throw InputError(error);

  const auto root = ResolveDataRoot(o.data);
  TrainingDataRequest request;
  request.protocol = protocol;
  request.representation = rep;
  request.subjects = o.subjects;
  request.actions = o.actions;
  request.val_from = o.val_from;
  request.val_stride = o.val_stride;
  PredictorModel model;
  if (o.body_from.empty()) {
    model = TrainBody(o, config, train, root, request, window);
  } else {
    // Keep a trained body; only the root (and what follows) is trained again.
    model = LoadPredictorModel(o.body_from);
    if (model.provenance.protocol != ProtocolToString(protocol)) {
      throw InputError(o.body_from, 0,
                       "was trained for protocol " + model.provenance.protocol + ", not " +
                           ProtocolToString(protocol));
    }
    model.root.reset();
    model.calibration = {};
    // A model retrained this way again keeps its body's command once.
    const std::string marker = "; root and calibration: ";
    std::string& command = model.provenance.command;
    if (const auto at = command.find(marker); at != std::string::npos) command.resize(at);
    command += marker + o.command_line;
    if (!o.quiet) std::printf("train: body model from %s\n", o.body_from.c_str());
    if (o.noise == "low_rank" && model.params.config().noise_rank == 0) {
      // The kept body's own training windows, for its residuals.
      TrainingDataRequest own = request;
      own.subjects = model.provenance.training_subjects;
      FitNoise(o, PrepareTrainingData(root, own), train.num_threads, &model.params);
    }
  }
  if (!o.no_root || !o.no_calibration) {
    const MotionSet set = Load50HzTrainingSet(root, request, model.provenance.training_subjects);
    if (!o.no_root) TrainRoot(o, set, request, window, &model);
    if (!o.no_calibration && o.calibrate_on.empty()) CalibrateOnTails(o, set, request, &model);
    if (!o.no_calibration && !o.calibrate_on.empty()) {
      CalibrateOnHeldOutSubjects(o, config, train, root, request, window, set, &model);
    }
  }
  SavePredictorModel(model, o.out);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!o.quiet) {
    std::printf("train: wrote %s (%lld parameters as GPyTorch counts them) in %.1f s\n",
                o.out.c_str(), static_cast<long long>(model.params.CountGpytorchParameters()),
                seconds);
  }
}

}  // namespace

void SetupTrainCommand(CLI::App& app) {
  auto o = std::make_shared<TrainCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "train", "Train the GP motion predictor (one LMC GP per joint dimension) and write a model");
  cmd->add_option("--out", o->out, "Model file to write (atomically)")->required();
  cmd->add_option("--data", o->data,
                  "Dataset root (default: $H36M_DIR, else ../shared/data/h3.6m)");
  cmd->add_option("--protocol", o->protocol,
                  "p1 (H 12, F 50; train S1 S5 S6 S7 S8) or p2 (H 50, F 25)")
      ->capture_default_str();
  cmd->add_option("--representation", o->representation, "6d, expmap or quaternion")
      ->capture_default_str();
  cmd->add_option("--subjects", o->subjects, "Training subjects (default: the protocol's)")
      ->delimiter(',');
  cmd->add_option("--actions", o->actions, "Only these actions (default: all 15)")->delimiter(',');
  cmd->add_option("--val-from", o->val_from,
                  "Validation windows: 'test' = every val-stride-th frame of the protocol's test "
                  "subjects (the paper's choice), 'train' = held-out training windows (no test "
                  "leakage), 'none'")
      ->check(CLI::IsMember({"test", "train", "none"}))
      ->capture_default_str();
  cmd->add_option("--val-stride", o->val_stride, "Frames between validation windows")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--epochs", o->train.max_epochs, "Maximum epochs")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--patience", o->train.patience, "Early-stopping patience (epochs)")
      ->capture_default_str();
  cmd->add_option("--minibatch", o->train.minibatch_size, "Windows per iteration")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--lr", o->train.adam_learning_rate, "Peak Adam learning rate")
      ->capture_default_str();
  cmd->add_option("--ngd-step", o->train.ngd_step_size, "Natural-gradient step size gamma")
      ->capture_default_str();
  cmd->add_option("--inducing", o->num_inducing, "Inducing points M")->capture_default_str();
  cmd->add_option("--latents", o->num_latents, "Latent GPs L")->capture_default_str();
  cmd->add_option("--kernel", o->kernel, "matern32, matern52 or rbf")->capture_default_str();
  cmd->add_flag("--no-linear", o->no_linear, "Leave out the linear kernel term");
  cmd->add_option("--noise", o->noise,
                  "Likelihood noise: 'shared' (the paper's: per-step sigma_t^2 plus one shared "
                  "sigma_0^2), 'per_task' (sigma_t^2 only), 'low_rank' (sigma_t^2 plus U U^T, a "
                  "residual correlated over the F steps, U of --noise-rank columns, fitted to "
                  "the residuals of a body trained with per_task) or 'low_rank_joint' (the same "
                  "noise trained with the body)")
      ->check(CLI::IsMember({"shared", "per_task", "low_rank", "low_rank_joint"}))
      ->capture_default_str();
  cmd->add_option("--noise-rank", o->noise_rank,
                  "Columns r of the low-rank noise factor U (with --noise low_rank or "
                  "low_rank_joint)")
      ->check(CLI::Range(1, 50))
      ->capture_default_str();
  cmd->add_flag("--per-latent-inducing", o->per_latent_inducing,
                "One set of inducing inputs per latent (default: shared)");
  cmd->add_option("--seed", o->train.seed, "Random seed (shuffling, initialisation)")
      ->capture_default_str();
  cmd->add_option("--threads", o->train.num_threads, "OpenMP threads (0 = all cores)")
      ->capture_default_str();
  cmd->add_flag("--no-root", o->no_root,
                "Do not train the learned root (global motion) forecaster");
  cmd->add_option("--body-from", o->body_from,
                  "Take the body model from this model file instead of training it (train the "
                  "root forecaster and the calibration only)");
  cmd->add_flag("--no-calibration", o->no_calibration,
                "Do not fit the per-step calibration factors on the held-out windows");
  cmd->add_flag("--no-scale-mixture", o->no_scale_mixture,
                "Calibrate the samples as one Gaussian per step, without the two-scale mixture "
                "that fits their 50, 80 and 95 % intervals at once");
  cmd->add_option("--calibrate-on", o->calibrate_on,
                  "Fit the calibration on these training subjects' sequences (comma-separated), "
                  "each forecast by a body and root trained without it (trained here unless a "
                  "--calibration-body is), the factors fitted on them all pooled "
                  "(cross-conformal); default: the held-out tails of every training sequence, "
                  "widen only")
      ->delimiter(',')
      ->option_text("SUBJECT[,SUBJECT...]");
  cmd->add_option("--calibration-body", o->calibration_body,
                  "With --calibrate-on: bodies trained without one of its subjects (each file "
                  "matched by its training subjects), comma-separated or repeated")
      ->delimiter(',')
      ->check(CLI::ExistingFile);
  cmd->add_option("--activity-bins", o->activity_bins,
                  "Fit the position calibration per bin of observed body activity (RMS joint "
                  "speed over the input window), split at its quantiles, and with it the feature "
                  "factors and the samples' mixture; 1 = one factor per step")
      ->check(CLI::Range(1, 10))
      ->capture_default_str();
  cmd->add_flag("--position-bins-only", o->position_bins_only,
                "Bin only the position calibration by activity: one feature factor and one "
                "sample mixture per step for every window (format 4's calibration)");
  cmd->add_option("--root-epochs", o->root_epochs, "Maximum epochs of the root forecaster")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_flag("--no-root-speed-bins", o->no_root_speed_bins,
                "Fit the root's variance model with one intercept, not one per speed bin");
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o, cmd]() {
    o->command_line = CommandLineOf(*cmd);
    RunTrainCommand(*o);
  });
}

}  // namespace foresight::cli
