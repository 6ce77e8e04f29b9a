// Implementation of window_forecast.h.
#include "window_forecast.h"

#include <algorithm>
#include <vector>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/skeleton.h"

namespace foresight::cli {

namespace {

nlohmann::json Vec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json Mat3(const Eigen::Matrix3d& m) {
  return {Vec3(m.row(0)), Vec3(m.row(1)), Vec3(m.row(2))};
}

}  // namespace

nlohmann::json MakeWindowForecastJson(const MotionPredictor& predictor, const Motion& motion,
                                      const WindowForecastRequest& request,
                                      const std::string& model_path) {
  const int H = predictor.num_input_frames(), F = predictor.num_output_frames();
  const int T = motion.num_frames();
  const int frame = request.frame < 0 ? H - 1 : request.frame;
  if (frame < H - 1 || frame + F >= T) {
    throw InputError("--frame " + std::to_string(frame) + " is out of range for " +
                     request.id.ToString() + ": it needs " + std::to_string(H) +
                     " observed frames up to it and " + std::to_string(F) +
                     " after it; valid: " + std::to_string(H - 1) + " .. " +
                     std::to_string(T - F - 1) + " (25 Hz frames)");
  }
  const Eigen::MatrixXd past = motion.values.middleCols(frame - H + 1, H);
  const Forecast forecast = predictor.CalcForecast(past);
  const int stat_samples = std::max(request.stat_samples, request.samples);
  SamplingOptions sampling{stat_samples, request.sampling, request.seed};
  const Occupancy occ = predictor.CalcOccupancy(forecast, past.col(H - 1), sampling);
  const Skeleton& skeleton = H36mSkeleton();
  const auto kept = KeptJoints();

  nlohmann::json out;
  out["model"] = model_path;
  out["sequence"] = {{"subject", request.id.subject},
                     {"action", request.id.action},
                     {"subaction", request.id.subaction}};
  out["frame"] = frame;
  out["fps"] = kProtocolFps;
  out["num_input_frames"] = H;
  out["num_steps"] = F;
  out["representation"] = RepresentationToString(predictor.model().norm.representation);
  out["sampling"] = SamplingModeToString(request.sampling);
  out["stat_samples"] = stat_samples;
  out["seed"] = request.seed;
  out["frame_note"] =
      "positions p_HJ [m] in the root frame H, archive axes (+y up), root rotation identity";
  out["joints"] = std::vector<int>(kept.begin(), kept.end());
  std::vector<std::string> names;
  for (int j : kept) names.push_back(skeleton.name[j]);
  out["joint_names"] = names;
  nlohmann::json steps = nlohmann::json::array();
  for (int k = 1; k <= F; ++k) {
    const Eigen::Matrix3Xd truth =
        CalcJointPositionsFromArchiveFrame(skeleton, motion.values.col(frame + k));
    nlohmann::json t_json = nlohmann::json::array(), m_json = nlohmann::json::array(),
                   c_json = nlohmann::json::array(), r_json = nlohmann::json::array();
    for (int j : kept) {
      t_json.push_back(Vec3(truth.col(j)));
      m_json.push_back(Vec3(occ.mean_p_HJ[k].col(j)));
      c_json.push_back(Mat3(occ.cov_p_HJ[k][j]));
      r_json.push_back(occ.CalcRadius95(k, j));
    }
    steps.push_back({{"k", k},
                     {"t", k / kProtocolFps},
                     {"truth", t_json},
                     {"mean", m_json},
                     {"cov", c_json},
                     {"radius95", r_json}});
  }
  out["steps"] = steps;
  if (request.samples > 0) {
    // Their own draws from the same seed (the statistics above used stat_samples draws).
    sampling.num_samples = request.samples;
    const PositionTrajectories traj = predictor.SamplePositions(forecast, sampling);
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
  return out;
}

}  // namespace foresight::cli
