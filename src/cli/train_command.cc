// `foresight train`: trains the batched GP predictor on Human3.6M and writes a model file.
//
//   foresight train --protocol p1 --out models/p1_6d.fsgp            # the paper's setting
//   foresight train --subjects S1 --actions walking --epochs 2 --out /tmp/m.fsgp   # a slice
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/train.h"
#include "foresight/predictor/training_data.h"

namespace foresight::cli {

namespace {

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
  int num_inducing = 25;
  int num_latents = 3;
  bool quiet = false;
  TrainOptions train;
  std::string command_line;
};

void RunTrainCommand(const TrainCommandOptions& o) {
  const auto start = std::chrono::steady_clock::now();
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
  cmd->add_flag("--per-latent-inducing", o->per_latent_inducing,
                "One set of inducing inputs per latent (default: shared)");
  cmd->add_option("--seed", o->train.seed, "Random seed (shuffling, initialisation)")
      ->capture_default_str();
  cmd->add_option("--threads", o->train.num_threads, "OpenMP threads (0 = all cores)")
      ->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o, cmd]() {
    std::ostringstream line;
    line << "foresight train";
    for (const CLI::Option* opt : cmd->get_options()) {
      if (opt->count() == 0 || opt->get_name() == "--help") continue;
      line << " " << opt->get_name();
      for (const auto& r : opt->results()) {
        if (opt->get_type_size() != 0) line << " " << r;
      }
    }
    o->command_line = line.str();
    RunTrainCommand(*o);
  });
}

}  // namespace foresight::cli
