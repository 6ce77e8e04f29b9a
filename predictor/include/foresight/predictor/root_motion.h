// Optional root motion for a forecast (issue 3): the predictor forecasts the body in the frame H
// of its newest root pose (Occupancy, forecast.h). A walking person's body moves with the root,
// so ApplyRootMotion carries the occupancy into the frame O in which the past root poses X_OH
// are given (W in the simulation) along a constant-velocity root model with growing
// uncertainty:
//
//   tau = k dt                                   (step k of the occupancy, dt = occupancy.dt)
//   p_k = p_last + v tau                         v: horizontal root velocity (up removed)
//   R_k = AngleAxis(omega tau, up) R_last        omega: yaw rate about `up`
//   mean_OJ,k = p_k + R_k mean_HJ,k
//   cov_OJ,k  = R_k cov_HJ,k R_kᵀ + s(tau)² (I - up upᵀ),   s(tau) = acceleration_sd tau² / 2
//
// v and omega are finite differences over the last velocity_window intervals of the past poses
// (fewer when fewer poses are given; a single pose gives zero velocity). s(tau) is the
// displacement standard deviation of a horizontal white acceleration that the constant-velocity
// model leaves out, added isotropically in the horizontal plane. MuJoCo-free.
//
//   std::vector<Eigen::Isometry3d> past_X_WH = ...;  // oldest first, 25 Hz
//   Occupancy occ_W = ApplyRootMotion(occ_H, past_X_WH, RootMotionOptions{});
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>
#include <string>

#include "foresight/predictor/forecast.h"

namespace foresight {

struct RootMotionOptions {
  int velocity_window = 5;       ///< intervals of past poses used for v and omega, >= 1
  double acceleration_sd = 0.5;  ///< [m/s²] unmodelled horizontal acceleration, >= 0
  double pose_dt = 0.04;         ///< [s] period of the past poses (25 Hz), > 0
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  ///< the vertical of O (unit length)
  /// False with *error like "RootMotionOptions::velocity_window = 0; must be >= 1".
  bool IsValid(std::string* error) const;
};

/// The root's estimated motion in O.
struct RootVelocity {
  Eigen::Vector3d v_O = Eigen::Vector3d::Zero();  ///< horizontal velocity, ⊥ up [m/s]
  double yaw_rate = 0.0;                          ///< about up, right-handed [rad/s]
  int num_intervals = 0;                          ///< intervals the estimate used (0: one pose)
};

/// v and omega from the last min(velocity_window, N - 1) intervals of past_X_OH (oldest first,
/// pose_dt apart). The yaw of each interval is the signed angle about up between the projections
/// of the root's most horizontal axis onto the horizontal plane (exact for rotations about up);
/// the intervals' yaws are summed, so turns faster than pi per interval are not resolved.
/// @throws std::invalid_argument if past_X_OH is empty or the options are invalid
RootVelocity EstimateRootVelocity(std::span<const Eigen::Isometry3d> past_X_OH,
                                  const RootMotionOptions& options);

/// occupancy_H (positions p_HJ in the frame H of the newest past pose, past_X_OH.back()) -> the
/// same occupancy in O along the constant-velocity root model of the file comment. Step 0 is only
/// changed in frame. sigma is the square root of the covariance diagonal (in O's axes). The
/// returned Occupancy's fields keep their names (mean_p_HJ, ...) but hold p_OJ.
/// @param[in] occupancy_H mean, sigma and cov for steps 0..F, every joint (as CalcOccupancy)
/// @param[in] past_X_OH root poses in O, oldest first, pose_dt apart; back() is H
/// @throws std::invalid_argument if past_X_OH is empty, the options are invalid or the
///   occupancy's sizes are inconsistent
Occupancy ApplyRootMotion(const Occupancy& occupancy_H,
                          std::span<const Eigen::Isometry3d> past_X_OH,
                          const RootMotionOptions& options = {});

}  // namespace foresight
