// Implementation of window_forecast.h.
#include "window_forecast.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/evaluation.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/root_forecast.h"
#include "foresight/predictor/root_motion.h"
#include "foresight/predictor/root_trajectory.h"
#include "foresight/predictor/skeleton.h"

namespace foresight::cli {

namespace {

nlohmann::json Vec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json Mat3(const Eigen::Matrix3d& m) {
  return {Vec3(m.row(0)), Vec3(m.row(1)), Vec3(m.row(2))};
}

nlohmann::json Components(const Eigen::Matrix3Xd& path) {
  nlohmann::json out;
  for (int c = 0; c < kNumRootComponents; ++c) {
    const Eigen::VectorXd row = path.row(c).transpose();
    out[RootComponentName(c)] = std::vector<double>(row.data(), row.data() + row.size());
  }
  return out;
}

// The "global" object: the occupancy occ_H of the window ending at 25 Hz frame `frame` carried
// along the root forecast into frame L (evaluation.h, "P1g"), and the root's own forecast.
nlohmann::json MakeGlobalJson(const MotionPredictor& predictor, const Motion& motion_50hz,
                              int frame, const Occupancy& occ_H, bool has_samples) {
  const int H = predictor.num_input_frames(), F = predictor.num_output_frames();
  const RootTrajectory root =
      IntegrateRootTrajectory(motion_50hz.values, 0, motion_50hz.num_frames() - 1);
  const GlobalWindow window = MakeGlobalWindow(motion_50hz, root, frame - H + 1, H, F);
  // The default root of this model: the last of MakeP1gMethods (learned if the model has a root
  // forecaster, else constant velocity; calibrated if the model carries position factors).
  std::vector<std::string> notes;
  const GlobalMethodList methods = MakeP1gMethods(predictor.model(), &notes);
  const GlobalMethod& method = methods.back();
  const Occupancy occ_L = CalcGlobalOccupancy(method, occ_H, window);

  // The root's forecast in the heading frame of the last observed pose (forward = +z of L,
  // lateral = +x, yaw about +y), per step: mean and standard deviation.
  Eigen::Matrix3Xd mean(3, F), sd(3, F);
  std::string root_note;
  if (method.root == GlobalRootMethod::kLearned) {
    const Forecast r =
        method.learned_root->CalcForecast(window.past_X_LH, Eigen::Vector3d::UnitY());
    mean = r.mean.transpose();
    sd = r.CalcMarginalVariance().transpose().cwiseMax(0.0).cwiseSqrt();
    root_note =
        "the model's learned root forecaster (RootForecaster), root and body independent "
        "(ApplyRootForecast)";
  } else {
    const RootMotionOptions& o = method.constant_velocity;
    const RootVelocity v = EstimateRootVelocity(window.past_X_LH, o);
    for (int k = 1; k <= F; ++k) {
      const double tau = k * occ_H.dt;
      mean(0, k - 1) = v.v_O.z() * tau;  // forward: +z of L
      mean(1, k - 1) = v.v_O.x() * tau;  // lateral: +x of L (up x forward)
      mean(2, k - 1) = v.yaw_rate * tau;
      sd(0, k - 1) = sd(1, k - 1) = 0.5 * o.acceleration_sd * tau * tau;
      sd(2, k - 1) = 0.0;
    }
    root_note = "constant velocity (ApplyRootMotion: velocity and yaw rate over the last " +
                std::to_string(o.velocity_window) + " intervals, horizontal acceleration sd " +
                std::to_string(o.acceleration_sd) +
                " m/s^2, no yaw uncertainty): the model has no root forecaster";
  }
  if (method.position_calibration.has_value())
    root_note += "; the model's position calibration applied";
  // The observed root path relative to the last observed pose.
  const Eigen::Matrix3Xd past_path =
      CalcRelativeRootPath(window.past_X_LH, H - 1, Eigen::Vector3d::UnitY());

  const auto kept = KeptJoints();
  nlohmann::json g;
  g["frame"] = "L";
  g["frame_note"] =
      "positions p_LJ [m] in the heading frame L of the window's last observed root pose (frame "
      "T): the archive's integrated root (heading and horizontal position, tilt dropped) places "
      "the body FK; archive axes, +y up, +z the person's heading at T, +x = up x forward; origin "
      "the root's horizontal position at T. The archive gives no world placement, so L stands in "
      "for the world frame";
  g["root_method"] = GlobalRootMethodToString(method.root);
  g["root_note"] = root_note;
  g["calibrated"] = method.position_calibration.has_value();
  g["notes"] = notes;
  g["root"] = {
      {"components", {"forward", "lateral", "yaw"}},
      {"units", {"m", "m", "rad"}},
      {"note",
       "the root's horizontal displacement and yaw change in the heading frame of the last "
       "observed root pose (forward = +z of L, lateral = +x, yaw about +y), steps 1..F"},
      {"mean", Components(mean)},
      {"sd", Components(sd)},
      {"truth", Components(window.true_root_path)},
      {"past", Components(past_path.leftCols(H - 1))}};
  nlohmann::json steps = nlohmann::json::array();
  for (int k = 1; k <= F; ++k) {
    nlohmann::json t_json = nlohmann::json::array(), m_json = nlohmann::json::array(),
                   c_json = nlohmann::json::array(), r_json = nlohmann::json::array();
    for (int j : kept) {
      t_json.push_back(Vec3(window.true_p_LJ[k - 1].col(j)));
      m_json.push_back(Vec3(occ_L.mean_p_HJ[k].col(j)));
      c_json.push_back(Mat3(occ_L.cov_p_HJ[k][j]));
      r_json.push_back(occ_L.CalcRadius95(k, j));
    }
    steps.push_back({{"k", k},
                     {"t", k / kProtocolFps},
                     {"truth", t_json},
                     {"mean", m_json},
                     {"cov", c_json},
                     {"radius95", r_json},
                     {"root_truth", Vec3(window.true_p_LJ[k - 1].col(0))},
                     {"root_mean", Vec3(occ_L.mean_p_HJ[k].col(0))},
                     {"root_radius95", occ_L.CalcRadius95(k, 0)}});
  }
  g["steps"] = steps;
  if (has_samples) {
    g["samples_note"] = "the top-level samples are body-only, in H (the root is not sampled)";
  }
  return g;
}

}  // namespace

nlohmann::json MakeWindowForecastJson(const MotionPredictor& predictor, const Motion& motion,
                                      const WindowForecastRequest& request,
                                      const std::string& model_path, const Motion* motion_50hz) {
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
  if (request.global) {
    FORESIGHT_THROW_UNLESS(motion_50hz != nullptr, "--global needs the 50 Hz recording");
    out["global"] = MakeGlobalJson(predictor, *motion_50hz, frame, occ, request.samples > 0);
  }
  return out;
}

}  // namespace foresight::cli
