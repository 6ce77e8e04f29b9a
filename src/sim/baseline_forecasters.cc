// The constant-velocity and oracle forecasters (baseline_forecasters.h).
#include "foresight/sim/baseline_forecasters.h"

#include <algorithm>
#include <cmath>

#include "foresight/predictor/error.h"
#include "foresight/predictor/skeleton.h"

namespace foresight::sim {
namespace {

/// An occupancy of F + 1 steps with zero means, sigmas and covariances.
Occupancy MakeZeroOccupancy(int num_steps, double dt) {
  Occupancy occ;
  occ.dt = dt;
  occ.mean_p_HJ.assign(num_steps + 1, Eigen::Matrix3Xd::Zero(3, kNumJoints));
  occ.sigma_p_HJ.assign(num_steps + 1, Eigen::Matrix3Xd::Zero(3, kNumJoints));
  occ.cov_p_HJ.assign(num_steps + 1,
                      std::vector<Eigen::Matrix3d>(kNumJoints, Eigen::Matrix3d::Zero()));
  return occ;
}

}  // namespace

bool ConstantVelocityOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "ConstantVelocityOptions::" + message;
    return false;
  };
  if (num_steps < 1) return fail("num_steps = " + std::to_string(num_steps) + "; must be >= 1");
  if (!(step_dt > 0.0) || !std::isfinite(step_dt)) return fail("step_dt must be finite and > 0");
  if (!(observation_dt > 0.0) || !std::isfinite(observation_dt)) {
    return fail("observation_dt must be finite and > 0");
  }
  if (!(acceleration_sd >= 0.0) || !std::isfinite(acceleration_sd)) {
    return fail("acceleration_sd must be finite and >= 0");
  }
  return true;
}

Occupancy CalcConstantVelocityOccupancy(const Eigen::Matrix3Xd& p_WJ_previous,
                                        const Eigen::Matrix3Xd& p_WJ_last,
                                        const ConstantVelocityOptions& options) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  FORESIGHT_THROW_UNLESS(p_WJ_previous.cols() == kNumJoints && p_WJ_last.cols() == kNumJoints,
                         "joint positions must be 3 x 32");
  const int F = options.num_steps;
  Occupancy occ = MakeZeroOccupancy(F, options.step_dt);
  const Eigen::Matrix3Xd v_WJ = (p_WJ_last - p_WJ_previous) / options.observation_dt;
  for (int k = 0; k <= F; ++k) {
    const double tau = k * options.step_dt;
    const double sigma = 0.5 * options.acceleration_sd * tau * tau;
    occ.mean_p_HJ[k] = p_WJ_last + tau * v_WJ;
    occ.sigma_p_HJ[k].setConstant(sigma);
    for (Eigen::Matrix3d& cov : occ.cov_p_HJ[k]) cov = sigma * sigma * Eigen::Matrix3d::Identity();
  }
  return occ;
}

Occupancy CalcOracleOccupancy(const HumanReplay& replay, int keyframe, int num_steps) {
  FORESIGHT_THROW_UNLESS(keyframe >= 0 && keyframe < replay.num_keyframes(),
                         "keyframe " + std::to_string(keyframe) + " outside the replay");
  FORESIGHT_THROW_UNLESS(num_steps >= 1);
  Occupancy occ = MakeZeroOccupancy(num_steps, HumanReplay::kKeyframeDt);
  HumanPose pose;
  for (int j = 0; j <= num_steps; ++j) {
    replay.CalcKeyframePose(std::min(keyframe + j, replay.num_keyframes() - 1), &pose);
    occ.mean_p_HJ[j] = pose.p_WJ;
  }
  return occ;
}

}  // namespace foresight::sim
