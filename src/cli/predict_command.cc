// `foresight predict`: the forecast of one window of a recording, as positions of the 16 kept
// joints: ground truth, mean and covariance per future step, optionally sampled trajectories,
// and with --global the same with the root motion applied plus the root's own forecast.
// The JSON schema is documented in README.md ("Scripting against the predictor").
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/forecast.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/skeleton.h"
#include "window_forecast.h"

namespace foresight::cli {

namespace {

struct PredictCommandOptions {
  std::string model;
  std::string data;
  std::string subject = "S9";
  std::string action = "walking";
  int subaction = 1;
  int frame = -1;
  int samples = 0;
  int stat_samples = 500;
  std::string sampling = "coherent";
  std::uint64_t seed = 0;
  bool json = false;
  bool global = false;
};

// --global in text form: the root's forecast and the whole-body error in frame L.
void PrintGlobal(const nlohmann::json& g) {
  std::printf("global (%s root; positions in the heading frame of the last observed root pose)\n",
              g["root_method"].get<std::string>().c_str());
  std::printf("%8s %22s %22s %22s %12s\n", "t [s]", "forward [m] mean/sd/true",
              "lateral [m] mean/sd/true", "yaw [rad] mean/sd/true", "error [m]");
  const nlohmann::json& root = g["root"];
  const int F = static_cast<int>(g["steps"].size());
  for (int k : {10, 25, 50}) {
    if (k > F) continue;
    const nlohmann::json& step = g["steps"][k - 1];
    double error = 0.0;
    const int J = static_cast<int>(step["mean"].size());
    for (int j = 0; j < J; ++j) {
      Eigen::Vector3d d;
      for (int c = 0; c < 3; ++c) {
        d[c] = step["truth"][j][c].get<double>() - step["mean"][j][c].get<double>();
      }
      error += d.norm() / J;
    }
    std::printf("%8.2f", k / kProtocolFps);
    for (const char* c : {"forward", "lateral", "yaw"}) {
      std::printf(" %7.3f/%6.3f/%7.3f", root["mean"][c][k - 1].get<double>(),
                  root["sd"][c][k - 1].get<double>(), root["truth"][c][k - 1].get<double>());
    }
    std::printf(" %12.4f\n", error);
  }
  std::printf("(error: mean over the %d kept joints of |truth - mean| in frame L)\n",
              static_cast<int>(g["steps"][0]["mean"].size()));
}

void RunPredictCommand(const PredictCommandOptions& o) {
  const MotionPredictor predictor(LoadPredictorModel(o.model));
  const SequenceId id{o.subject, o.action, o.subaction};
  const Motion motion_50hz = ReadMotion(ResolveDataRoot(o.data), id);
  const Motion motion = DownsampleTo25Hz(motion_50hz);
  WindowForecastRequest request;
  request.id = id;
  request.frame = o.frame;
  request.samples = o.samples;
  request.stat_samples = o.stat_samples;
  request.sampling = StringToSamplingMode(o.sampling);
  request.seed = o.seed;
  request.global = o.global;
  const nlohmann::json out =
      MakeWindowForecastJson(predictor, motion, request, o.model, &motion_50hz);
  if (o.json) {
    std::printf("%s\n", out.dump().c_str());
    return;
  }
  const int H = out["num_input_frames"], F = out["num_steps"];
  std::printf("%s frame %d (25 Hz): forecast of %d steps (%.2f s) from %d observed frames\n",
              id.ToString().c_str(), out["frame"].get<int>(), F, F / kProtocolFps, H);
  std::printf("%-16s %8s %10s %10s\n", "joint", "t [s]", "error [m]", "r95 [m]");
  const auto error = [&](int k, int j) {
    const nlohmann::json& step = out["steps"][k - 1];
    Eigen::Vector3d d;
    for (int c = 0; c < 3; ++c)
      d[c] = step["truth"][j][c].get<double>() - step["mean"][j][c].get<double>();
    return d.norm();
  };
  const int num_joints = static_cast<int>(out["joints"].size());
  for (int k : {10, 25, 50}) {
    if (k > F) continue;
    for (int j = 0; j < num_joints; ++j) {
      std::printf("%-16s %8.2f %10.4f %10.4f\n", out["joint_names"][j].get<std::string>().c_str(),
                  k / kProtocolFps, error(k, j), out["steps"][k - 1]["radius95"][j].get<double>());
    }
  }
  const int k1 = std::min(F, 25);
  double sum = 0.0;
  for (int j = 0; j < num_joints; ++j) sum += error(k1, j);
  std::printf("mean position error at %.2f s over the %d kept joints: %.4f m\n", k1 / kProtocolFps,
              num_joints, sum / num_joints);
  if (o.global) PrintGlobal(out["global"]);
}

}  // namespace

void SetupPredictCommand(CLI::App& app) {
  auto o = std::make_shared<PredictCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "predict", "Forecast one window of a recording: positions of the 16 kept joints per step");
  cmd->add_option("--model", o->model, "Model file (foresight train --out)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--data", o->data,
                  "Dataset root (default: $H36M_DIR, else ../shared/data/h3.6m)");
  cmd->add_option("--subject", o->subject, "Subject, e.g. S9")->capture_default_str();
  cmd->add_option("--action", o->action, "Action, e.g. walking")->capture_default_str();
  cmd->add_option("--sub", o->subaction, "Subaction (1 or 2)")
      ->check(CLI::Range(1, 2))
      ->capture_default_str();
  cmd->add_option("--frame", o->frame,
                  "Last observed frame T (25 Hz index); default: the first possible (H - 1)");
  cmd->add_option("--samples", o->samples, "Also output N sampled position trajectories")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--stat-samples", o->stat_samples,
                  "Samples behind the mean and covariance of each joint and step")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--sampling", o->sampling, "coherent (full covariance) or independent (per step)")
      ->check(CLI::IsMember({"coherent", "independent"}))
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Random seed of the samples")->capture_default_str();
  cmd->add_flag("--json", o->json, "Print JSON (schema in README.md)");
  cmd->add_flag("--global", o->global,
                "Also the forecast with the root motion applied, in the heading frame of the "
                "last observed root pose, and the root's own forecast (learned if the model has "
                "a root forecaster, else constant velocity)");
  cmd->callback([o]() { RunPredictCommand(*o); });
}

}  // namespace foresight::cli
