// The root (Hips) trajectory of a recording, integrated from the archive's per-frame increments
// (evaluation.md 1), and the root path of a window relative to its newest pose: what the learned
// root forecaster (root_forecast.h) is trained on and conditioned on, and what the simulation's
// replay places in the world.
//
// Frames: A is the archive frame of the trajectory's first frame (+y up, the person faces +z,
// hips at the origin); H the root at frame f, X_AH = [RotY(heading_f), (x_f, 0, z_f)]. The root's
// tilt is dropped: the increments integrate to a drifting tilt of tens of degrees over a clip, so
// only the heading and the horizontal translation are kept (as the replay does).
//
//   const RootTrajectory root = IntegrateRootTrajectory(motion_50hz.values, 0, last);
//   std::vector<Eigen::Isometry3d> X_AH = ...;  // root.Pose(i) for a window's frames
//   const Eigen::Matrix3Xd path = CalcRelativeRootPath(X_AH, X_AH.size() - 1,
//   Eigen::Vector3d::UnitY());
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>
#include <vector>

namespace foresight {

/// Heading and horizontal root position at every integrated frame.
struct RootTrajectory {
  std::vector<double> heading;            ///< about +y_A from +z_A, unwrapped [rad]
  std::vector<Eigen::Vector2d> position;  ///< (x, z) of the root in A [m]
  int size() const { return static_cast<int>(heading.size()); }
  /// X_AH of entry i: [RotY(heading[i]), (x, 0, z)]. @pre 0 <= i < size()
  Eigen::Isometry3d Pose(int i) const;
};

/// Integrates the root increments of values (99 x T archive frames at the file's 50 Hz; the
/// increments are per 50 Hz frame) from first_frame to last_frame inclusive, as MA's
/// revert_coordinate_space in column form: G_f = G_{f-1} Exp(r0_f), T_f = T_{f-1} + G_{f-1} inc_f
/// (mm -> m). Entry 0 is first_frame with G = I, T = 0 (its own increment refers to the frame
/// before); the heading is unwrapped across +-pi.
/// @throws std::invalid_argument if values is not 99 rows or the frame range is empty or outside
RootTrajectory IntegrateRootTrajectory(const Eigen::Ref<const Eigen::MatrixXd>& values,
                                       int first_frame, int last_frame);

/// The heading frame of a root pose X_OH in a frame O with vertical `up`: forward is H's +z axis
/// projected onto the horizontal plane, lateral = up x forward (H's +x for a heading-only pose).
struct HeadingFrame {
  Eigen::Vector3d origin;
  Eigen::Vector3d forward;
  Eigen::Vector3d lateral;
};
/// @throws std::invalid_argument if H's +z axis is vertical (no heading)
HeadingFrame CalcHeadingFrame(const Eigen::Isometry3d& X_OH, const Eigen::Vector3d& up);

/// Rows: forward and lateral displacement [m] of each pose's origin from poses[reference]'s, in
/// the latter's heading frame, and the yaw [rad] of each pose's heading relative to it (about up,
/// summed over consecutive poses, so turns beyond pi accumulate). Column i is poses[i]; column
/// `reference` is 0. @throws std::invalid_argument if reference is out of range
Eigen::Matrix3Xd CalcRelativeRootPath(std::span<const Eigen::Isometry3d> poses, int reference,
                                      const Eigen::Vector3d& up);

}  // namespace foresight
