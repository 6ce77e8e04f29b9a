// The one place where MuJoCo's memory layout meets Eigen (style.md 2.3): d->xpos + 3*b is p_WB,
// d->xmat + 9*b is R_WB stored row-major, and quaternions are (w, x, y, z) in MuJoCo while
// Eigen's Quaterniond stores (x, y, z, w) internally.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace foresight::sim {

/// p (3) from a MuJoCo position array.
inline Eigen::Vector3d PositionFromMj(const mjtNum* p) { return {p[0], p[1], p[2]}; }
inline void PositionToMj(const Eigen::Vector3d& p, mjtNum* out) {
  out[0] = p.x();
  out[1] = p.y();
  out[2] = p.z();
}

/// R (3 x 3) from a MuJoCo row-major 9-array (xmat, geom_xmat, site_xmat).
inline Eigen::Matrix3d RotationFromMjMat(const mjtNum* mat) {
  return Eigen::Map<const Eigen::Matrix<mjtNum, 3, 3, Eigen::RowMajor>>(mat);
}

/// A unit quaternion from MuJoCo's (w, x, y, z).
inline Eigen::Quaterniond QuaternionFromMj(const mjtNum* q) {
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
}
/// Writes q as MuJoCo's (w, x, y, z).
inline void QuaternionToMj(const Eigen::Quaterniond& q, mjtNum* out) {
  out[0] = q.w();
  out[1] = q.x();
  out[2] = q.y();
  out[3] = q.z();
}

/// X_WB of body b from mjData after mj_kinematics.
inline Eigen::Isometry3d BodyPoseFromMj(const mjData* d, int b) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = RotationFromMjMat(d->xmat + 9 * b);
  X.translation() = PositionFromMj(d->xpos + 3 * b);
  return X;
}

}  // namespace foresight::sim
