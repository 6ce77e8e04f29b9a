// The two baseline forecasters every safety result is compared against (architecture.md: they
// plug in where the GP's Occupancy does). Both return an Occupancy in W (the fields keep their
// names mean_p_HJ, ... but hold p_WJ, as ApplyRootMotion's output does), which
// CalcPredictedRegions (prediction.h) turns into the same part regions as the GP's:
//
//   constant velocity  every joint keeps its last observed velocity: with the two newest
//                      observed 25 Hz keyframes p_prev, p_last (observation_dt apart),
//                        v       = (p_last - p_prev) / observation_dt
//                        mean_k  = p_last + v k dt                       k = 0..F
//                        sigma_k = acceleration_sd (k dt)^2 / 2  per axis (x, y, z of W)
//                      i.e. the displacement standard deviation of a white acceleration the
//                      model leaves out, as the GP's root model (root_motion.h) grows its
//                      horizontal uncertainty; cov_k = sigma_k^2 I.
//   oracle             the recording's true future: mean_k = the replay keyframe k0 + k
//                      (clamped at the recording's last keyframe), sigma = 0. Only the oracle
//                      reads the future; it bounds what any forecaster could achieve.
//
// Frames: W the work cell's world (replay.h), positions [m], times [s]. MuJoCo-free.
//
//   const Occupancy occ = CalcConstantVelocityOccupancy(p_WJ_prev, p_WJ_last, {});
//   const auto regions = CalcPredictedRegions(occ, region_options);
#pragma once

#include <Eigen/Core>
#include <string>

#include "foresight/predictor/forecast.h"
#include "foresight/sim/replay.h"

namespace foresight::sim {

/// Options of the constant-velocity forecaster.
struct ConstantVelocityOptions {
  int num_steps = 50;            ///< F, predicted steps, >= 1
  double step_dt = 0.04;         ///< dt between predicted steps [s], > 0
  double observation_dt = 0.04;  ///< time between the two observed poses [s], > 0
  double acceleration_sd = 0.5;  ///< [m/s^2] unmodelled acceleration per axis, >= 0
  /// False with *error like "ConstantVelocityOptions::num_steps = 0; must be >= 1".
  bool IsValid(std::string* error) const;
};

/// The constant-velocity extrapolation of the file comment.
/// @param[in] p_WJ_previous (3 x 32) joint positions of the older observed keyframe, in W [m]
/// @param[in] p_WJ_last (3 x 32) joint positions of the newest observed keyframe, in W [m]
/// @returns F + 1 steps (step 0 = p_WJ_last with sigma 0), dt = options.step_dt
/// @throws std::invalid_argument if the options are invalid or the sizes are not 3 x 32
Occupancy CalcConstantVelocityOccupancy(const Eigen::Matrix3Xd& p_WJ_previous,
                                        const Eigen::Matrix3Xd& p_WJ_last,
                                        const ConstantVelocityOptions& options = {});

/// The oracle: step j = 0..num_steps is replay keyframe min(keyframe + j, num_keyframes - 1),
/// sigma and cov zero, dt = HumanReplay::kKeyframeDt.
/// @throws std::invalid_argument if keyframe is outside the replay or num_steps < 1
Occupancy CalcOracleOccupancy(const HumanReplay& replay, int keyframe, int num_steps = 50);

}  // namespace foresight::sim
