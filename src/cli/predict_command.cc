// `foresight predict`: the forecast of one window of a recording, as positions of the 16 kept
// joints: ground truth, mean and covariance per future step, optionally sampled trajectories.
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
};

nlohmann::json Vec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json Mat3(const Eigen::Matrix3d& m) {
  return {Vec3(m.row(0)), Vec3(m.row(1)), Vec3(m.row(2))};
}

void RunPredictCommand(const PredictCommandOptions& o) {
  const PredictorModel model_data = LoadPredictorModel(o.model);
  const MotionPredictor predictor(model_data);
  const int H = predictor.num_input_frames(), F = predictor.num_output_frames();
  const auto root = ResolveDataRoot(o.data);
  const SequenceId id{o.subject, o.action, o.subaction};
  const Motion motion = DownsampleTo25Hz(ReadMotion(root, id));
  const int T = motion.num_frames();
  const int frame = o.frame < 0 ? H - 1 : o.frame;
  if (frame < H - 1 || frame + F >= T) {
    throw InputError("--frame " + std::to_string(frame) + " is out of range for " + id.ToString() +
                     ": it needs " + std::to_string(H) + " observed frames up to it and " +
                     std::to_string(F) + " after it; valid: " + std::to_string(H - 1) + " .. " +
                     std::to_string(T - F - 1) + " (25 Hz frames)");
  }
  const Eigen::MatrixXd past = motion.values.middleCols(frame - H + 1, H);
  const Forecast forecast = predictor.CalcForecast(past);
  SamplingOptions sampling{std::max(o.stat_samples, o.samples), StringToSamplingMode(o.sampling),
                           o.seed};
  const Occupancy occ = predictor.CalcOccupancy(forecast, past.col(H - 1), sampling);
  PositionTrajectories traj;
  if (o.samples > 0) {
    // The first o.samples draws of the same stream as the statistics above.
    sampling.num_samples = o.samples;
    traj = predictor.SamplePositions(forecast, sampling);
  }
  const Skeleton& skeleton = H36mSkeleton();
  const auto kept = KeptJoints();

  nlohmann::json out;
  out["model"] = o.model;
  out["sequence"] = {{"subject", id.subject}, {"action", id.action}, {"subaction", id.subaction}};
  out["frame"] = frame;
  out["fps"] = kProtocolFps;
  out["num_input_frames"] = H;
  out["num_steps"] = F;
  out["representation"] = RepresentationToString(model_data.norm.representation);
  out["sampling"] = o.sampling;
  out["stat_samples"] = std::max(o.stat_samples, o.samples);
  out["seed"] = o.seed;
  out["frame_note"] =
      "positions p_HJ [m] in the root frame H, archive axes (+y up), root rotation identity";
  out["joints"] = std::vector<int>(kept.begin(), kept.end());
  std::vector<std::string> names;
  for (int j : kept) names.push_back(skeleton.name[j]);
  out["joint_names"] = names;
  nlohmann::json steps = nlohmann::json::array();
  double err_sum_1s = 0.0;
  for (int k = 1; k <= F; ++k) {
    const Eigen::Matrix3Xd truth =
        CalcJointPositionsFromArchiveFrame(skeleton, motion.values.col(frame + k));
    nlohmann::json step;
    step["k"] = k;
    step["t"] = k / kProtocolFps;
    nlohmann::json t_json = nlohmann::json::array(), m_json = nlohmann::json::array(),
                   c_json = nlohmann::json::array(), r_json = nlohmann::json::array();
    for (int j : kept) {
      t_json.push_back(Vec3(truth.col(j)));
      m_json.push_back(Vec3(occ.mean_p_HJ[k].col(j)));
      c_json.push_back(Mat3(occ.cov_p_HJ[k][j]));
      r_json.push_back(occ.CalcRadius95(k, j));
      if (k == std::min(F, 25)) err_sum_1s += (truth.col(j) - occ.mean_p_HJ[k].col(j)).norm();
    }
    step["truth"] = t_json;
    step["mean"] = m_json;
    step["cov"] = c_json;
    step["radius95"] = r_json;
    steps.push_back(step);
  }
  out["steps"] = steps;
  if (o.samples > 0) {
    nlohmann::json samples = nlohmann::json::array();
    for (const auto& s : traj.p_HJ) {
      nlohmann::json frames = nlohmann::json::array();
      for (const auto& p : s) {
        nlohmann::json joints = nlohmann::json::array();
        for (int j : kept) joints.push_back(Vec3(p.col(j)));
        frames.push_back(joints);
      }
      samples.push_back(frames);
    }
    out["samples"] = samples;
  }
  if (o.json) {
    std::printf("%s\n", out.dump().c_str());
    return;
  }
  std::printf("%s frame %d (25 Hz): forecast of %d steps (%.2f s) from %d observed frames\n",
              id.ToString().c_str(), frame, F, F / kProtocolFps, H);
  std::printf("%-16s %8s %10s %10s\n", "joint", "t [s]", "error [m]", "r95 [m]");
  for (int k : {10, 25, 50}) {
    if (k > F) continue;
    const Eigen::Matrix3Xd truth =
        CalcJointPositionsFromArchiveFrame(skeleton, motion.values.col(frame + k));
    for (int j : kept) {
      std::printf("%-16s %8.2f %10.4f %10.4f\n", skeleton.name[j].c_str(), k / kProtocolFps,
                  (truth.col(j) - occ.mean_p_HJ[k].col(j)).norm(), occ.CalcRadius95(k, j));
    }
  }
  std::printf("mean position error at %.2f s over the 16 kept joints: %.4f m\n",
              std::min(F, 25) / kProtocolFps, err_sum_1s / kept.size());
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
  cmd->callback([o]() { RunPredictCommand(*o); });
}

}  // namespace foresight::cli
