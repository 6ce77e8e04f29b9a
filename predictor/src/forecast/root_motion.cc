// Constant-velocity root motion for an occupancy (root_motion.h).
#include "foresight/predictor/root_motion.h"

#include <cmath>
#include <numbers>

#include "foresight/predictor/error.h"

namespace foresight {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

/// The signed angle about unit `up` from a to b after both are projected onto the plane ⊥ up
/// [rad], in (-pi, pi]; 0 if either projection vanishes.
double SignedAngleAbout(const Vector3d& up, const Vector3d& a, const Vector3d& b) {
  const Vector3d a_h = a - up.dot(a) * up;
  const Vector3d b_h = b - up.dot(b) * up;
  if (a_h.norm() < 1e-12 || b_h.norm() < 1e-12) return 0.0;
  return std::atan2(up.dot(a_h.cross(b_h)), a_h.dot(b_h));
}

}  // namespace

bool RootMotionOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "RootMotionOptions::" + message;
    return false;
  };
  if (velocity_window < 1) {
    return fail("velocity_window = " + std::to_string(velocity_window) + "; must be >= 1");
  }
  if (!(acceleration_sd >= 0.0) || !std::isfinite(acceleration_sd)) {
    return fail("acceleration_sd = " + std::to_string(acceleration_sd) +
                "; must be finite and >= 0");
  }
  if (!(pose_dt > 0.0) || !std::isfinite(pose_dt)) {
    return fail("pose_dt = " + std::to_string(pose_dt) + "; must be finite and > 0");
  }
  if (!up.allFinite() || std::abs(up.norm() - 1.0) > 1e-9) {
    return fail("up must be a unit vector");
  }
  return true;
}

RootVelocity EstimateRootVelocity(std::span<const Eigen::Isometry3d> past_X_OH,
                                  const RootMotionOptions& options) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  FORESIGHT_THROW_UNLESS(!past_X_OH.empty(), "no past root poses");
  RootVelocity out;
  const int n = static_cast<int>(past_X_OH.size());
  out.num_intervals = std::min(options.velocity_window, n - 1);
  if (out.num_intervals == 0) return out;
  const Vector3d& up = options.up;
  const Eigen::Isometry3d& X_first = past_X_OH[n - 1 - out.num_intervals];
  const Eigen::Isometry3d& X_last = past_X_OH[n - 1];
  const double T = out.num_intervals * options.pose_dt;
  const Vector3d dp = X_last.translation() - X_first.translation();
  out.v_O = (dp - up.dot(dp) * up) / T;
  // The root axis closest to horizontal at the window's start keeps its horizontal projection
  // well defined (for a heading-only pose any axis ⊥ up works; with tilt this is the robust one).
  int axis = 0;
  for (int i = 1; i < 3; ++i) {
    if (std::abs(up.dot(X_first.linear().col(i))) < std::abs(up.dot(X_first.linear().col(axis)))) {
      axis = i;
    }
  }
  // Summed per interval so that a turn of more than pi over the whole window is still counted.
  double yaw = 0.0;
  for (int i = n - 1 - out.num_intervals; i < n - 1; ++i) {
    yaw +=
        SignedAngleAbout(up, past_X_OH[i].linear().col(axis), past_X_OH[i + 1].linear().col(axis));
  }
  out.yaw_rate = yaw / T;
  return out;
}

Occupancy ApplyRootMotion(const Occupancy& occupancy_H,
                          std::span<const Eigen::Isometry3d> past_X_OH,
                          const RootMotionOptions& options) {
  const RootVelocity velocity = EstimateRootVelocity(past_X_OH, options);
  const size_t num_steps = occupancy_H.mean_p_HJ.size();
  FORESIGHT_THROW_UNLESS(num_steps >= 1, "empty occupancy");
  FORESIGHT_THROW_UNLESS(
      occupancy_H.sigma_p_HJ.size() == num_steps && occupancy_H.cov_p_HJ.size() == num_steps,
      "occupancy mean, sigma and cov must have the same number of steps");
  const Vector3d& up = options.up;
  const Matrix3d horizontal = Matrix3d::Identity() - up * up.transpose();
  const Eigen::Isometry3d& X_OH = past_X_OH.back();
  Occupancy out;
  out.dt = occupancy_H.dt;
  out.mean_p_HJ.resize(num_steps);
  out.sigma_p_HJ.resize(num_steps);
  out.cov_p_HJ.resize(num_steps);
  for (size_t k = 0; k < num_steps; ++k) {
    const Eigen::Matrix3Xd& mean_HJ = occupancy_H.mean_p_HJ[k];
    const int num_joints = static_cast<int>(mean_HJ.cols());
    FORESIGHT_THROW_UNLESS(occupancy_H.sigma_p_HJ[k].cols() == num_joints &&
                               static_cast<int>(occupancy_H.cov_p_HJ[k].size()) == num_joints,
                           "occupancy step " + std::to_string(k) + " has inconsistent sizes");
    const double tau = static_cast<double>(k) * occupancy_H.dt;
    const Matrix3d R_k =
        Eigen::AngleAxisd(velocity.yaw_rate * tau, up).toRotationMatrix() * X_OH.linear();
    const Vector3d p_k = X_OH.translation() + velocity.v_O * tau;
    const double s = 0.5 * options.acceleration_sd * tau * tau;
    out.mean_p_HJ[k] = (R_k * mean_HJ).colwise() + p_k;
    out.sigma_p_HJ[k].resize(3, num_joints);
    out.cov_p_HJ[k].resize(num_joints);
    for (int j = 0; j < num_joints; ++j) {
      Matrix3d cov = R_k * occupancy_H.cov_p_HJ[k][j] * R_k.transpose() + (s * s) * horizontal;
      // Exact symmetry despite rounding (the products above need not round symmetrically).
      for (int a = 0; a < 3; ++a) {
        for (int b = a + 1; b < 3; ++b) cov(a, b) = cov(b, a) = 0.5 * (cov(a, b) + cov(b, a));
      }
      out.cov_p_HJ[k][j] = cov;
      out.sigma_p_HJ[k].col(j) = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
    }
  }
  return out;
}

}  // namespace foresight
