// Root trajectories (root_trajectory.h).
#include "foresight/predictor/root_trajectory.h"

#include <cmath>
#include <numbers>

#include "foresight/predictor/error.h"
#include "foresight/predictor/rotation.h"

namespace foresight {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kTwoPi = 2.0 * std::numbers::pi;

/// The angle of G's forward axis G e_z in the horizontal x-z plane, about +y from +z.
double HeadingOf(const Matrix3d& G) { return std::atan2(G(0, 2), G(2, 2)); }

/// Signed angle about unit `up` from a to b (both horizontal, nonzero), in (-pi, pi].
double SignedAngle(const Vector3d& up, const Vector3d& a, const Vector3d& b) {
  return std::atan2(up.dot(a.cross(b)), a.dot(b));
}

}  // namespace

Eigen::Isometry3d RootTrajectory::Pose(int i) const {
  FORESIGHT_THROW_UNLESS(i >= 0 && i < size(), "RootTrajectory::Pose index out of range");
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(heading[i], Vector3d::UnitY()).toRotationMatrix();
  X.translation() = Vector3d(position[i].x(), 0.0, position[i].y());
  return X;
}

RootTrajectory IntegrateRootTrajectory(const Eigen::Ref<const Eigen::MatrixXd>& values,
                                       int first_frame, int last_frame) {
  FORESIGHT_THROW_UNLESS(values.rows() == 99, "expected 99 archive values per frame");
  FORESIGHT_THROW_UNLESS(
      first_frame >= 0 && first_frame <= last_frame && last_frame < values.cols(),
      "frame range [" + std::to_string(first_frame) + ", " + std::to_string(last_frame) +
          "] outside the recording's " + std::to_string(values.cols()) + " frames");
  RootTrajectory out;
  const int n = last_frame - first_frame + 1;
  out.heading.reserve(n);
  out.position.reserve(n);
  Matrix3d G = Matrix3d::Identity();
  Vector3d T = Vector3d::Zero();
  double heading_prev = 0.0, unwrapped = 0.0;
  out.heading.push_back(0.0);
  out.position.emplace_back(0.0, 0.0);
  for (int f = first_frame + 1; f <= last_frame; ++f) {
    const Matrix3d G_prev = G;
    G = G_prev * ExpmapToRotation(values.col(f).segment<3>(3));
    T += G_prev * (values.col(f).head<3>() / 1000.0);  // mm -> m, once
    const double heading = HeadingOf(G);
    const double delta = heading - heading_prev;
    unwrapped += delta - kTwoPi * std::round(delta / kTwoPi);
    heading_prev = heading;
    out.heading.push_back(unwrapped);
    out.position.emplace_back(T.x(), T.z());
  }
  return out;
}

HeadingFrame CalcHeadingFrame(const Eigen::Isometry3d& X_OH, const Eigen::Vector3d& up) {
  const Vector3d z = X_OH.linear().col(2);
  Vector3d forward = z - up.dot(z) * up;
  FORESIGHT_THROW_UNLESS(forward.norm() > 1e-9, "the root's forward axis is vertical");
  forward.normalize();
  return {X_OH.translation(), forward, up.cross(forward)};
}

Eigen::Matrix3Xd CalcRelativeRootPath(std::span<const Eigen::Isometry3d> poses, int reference,
                                      const Eigen::Vector3d& up) {
  const int n = static_cast<int>(poses.size());
  FORESIGHT_THROW_UNLESS(reference >= 0 && reference < n, "reference pose out of range");
  std::vector<HeadingFrame> frames;
  frames.reserve(n);
  for (const auto& X : poses) frames.push_back(CalcHeadingFrame(X, up));
  const HeadingFrame& ref = frames[reference];
  Eigen::Matrix3Xd path(3, n);
  for (int i = 0; i < n; ++i) {
    const Vector3d d = frames[i].origin - ref.origin;
    path(0, i) = ref.forward.dot(d);
    path(1, i) = ref.lateral.dot(d);
  }
  // Yaw accumulated outward from the reference, one interval at a time.
  path(2, reference) = 0.0;
  for (int i = reference + 1; i < n; ++i) {
    path(2, i) = path(2, i - 1) + SignedAngle(up, frames[i - 1].forward, frames[i].forward);
  }
  for (int i = reference - 1; i >= 0; --i) {
    path(2, i) = path(2, i + 1) - SignedAngle(up, frames[i].forward, frames[i + 1].forward);
  }
  return path;
}

}  // namespace foresight
