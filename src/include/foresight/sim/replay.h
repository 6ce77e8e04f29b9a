// Kinematic replay of a Human3.6M recording in the work cell (safety.md 8.1a): our FK of the
// archive's exp-maps, placed in W, interpolated from 25 Hz to any time, written to the mocap
// bones of the humanoid (humanoid.h) so that the robot can never push the person.
//
// Frames and the one Y-up -> Z-up conversion (all of it is in this file's .cc):
//   A  the archive's frame of the start pose: +y up, the person faces +z, hips at the origin.
//   H  the human root (Hips) at time t: X_AH = [RotY(psi(t)), T_A(t)], the recording's heading
//      psi and horizontal root translation T_A, integrated from the archive's per-frame
//      increments (evaluation.md 1: translation in mm in the root frame, the root exp-map as an
//      increment), or the identity when root motion is frozen.
//   W  the world: X_WA = Trans(position + hip_height z_W) RotZ(yaw) R_WA0, with
//      R_WA0 = [[0,0,1],[1,0,0],[0,1,0]] (archive z -> world x, x -> y, y -> z). At yaw = 0 the
//      person faces +x_W. hip_height puts the lowest foot joint of the start pose foot_clearance
//      above position.z (the floor when position.z = 0).
// The root's tilt is not replayed: the archive's root increments integrate to a drifting tilt
// (tens of degrees over a clip), so only the heading is kept and the vertical component of the
// translation is dropped. Joint rotations below the root are exact.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/predictor/skeleton.h"

namespace foresight::sim {

class Scene;

/// Where and how the person is replayed.
struct ReplayOptions {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< start root position in W; z = floor [m]
  double yaw = 0.0;                ///< heading about +z_W of the start pose [rad]
  bool apply_root_motion = false;  ///< replay heading and horizontal root translation
  double foot_clearance = 0.06;    ///< lowest foot joint above the floor at the start [m]
  bool IsValid(std::string* error) const;
};

/// The person at one instant, in W.
struct HumanPose {
  double t = 0.0;                                                 ///< replay time [s]
  Eigen::Isometry3d X_WH = Eigen::Isometry3d::Identity();         ///< the root (Hips) pose
  Eigen::Matrix3Xd p_WJ = Eigen::Matrix3Xd::Zero(3, kNumJoints);  ///< (3 x 32) joint origins [m]
  std::vector<Eigen::Matrix3d> R_WJ = std::vector<Eigen::Matrix3d>(kNumJoints);  ///< (32)
};

/// A recording prepared for replay: 25 Hz keyframes (the archive's even frames) from start_frame.
/// Its const methods may be called from several threads at once.
class HumanReplay {
 public:
  /// @param[in] motion the recording at 50 Hz (motion_io.h)
  /// @param[in] start_frame first archive frame (50 Hz) to replay
  /// @param[in] duration replay length [s]; the keyframes must cover it
  /// @throws InputError naming the sequence if the recording is too short for start + duration
  /// @throws std::invalid_argument if options are invalid or start_frame < 0
  HumanReplay(const Motion& motion, int start_frame, double duration,
              const ReplayOptions& options = {});

  static constexpr double kKeyframeDt = 0.04;  ///< 25 Hz [s]

  double duration() const { return duration_; }
  int num_keyframes() const { return static_cast<int>(keyframe_root_T_.size()); }
  double hip_height() const { return hip_height_; }
  const ReplayOptions& options() const { return options_; }

  /// The pose at replay time t (clamped to [0, duration]): local joint rotations and the
  /// heading slerped, the root translation lerped between the neighbouring keyframes, then FK.
  void CalcPose(double t, HumanPose* pose) const;
  /// The exact pose of keyframe k (time k * kKeyframeDt).
  void CalcKeyframePose(int k, HumanPose* pose) const;
  /// Local joint rotations R_PJ (32, root = I) of keyframe k, for a predictor's input window.
  std::vector<Eigen::Matrix3d> KeyframeRotations(int k) const;

  /// Writes each humanoid bone's X_WP into d->mocap_pos / mocap_quat.
  static void ApplyToMocap(const Scene& scene, const HumanPose& pose, mjData* d);

 private:
  void CalcPoseFrom(const std::array<Eigen::Matrix3d, kNumJoints>& R_PJ, double heading,
                    const Eigen::Vector3d& T_A, double t, HumanPose* pose) const;

  ReplayOptions options_;
  double duration_ = 0.0;
  double hip_height_ = 0.0;
  std::vector<std::array<Eigen::Matrix3d, kNumJoints>> keyframe_R_PJ_;     ///< (K) x 32
  std::vector<std::array<Eigen::Quaterniond, kNumJoints>> keyframe_q_PJ_;  ///< (K) x 32
  std::vector<double> keyframe_heading_;          ///< (K) psi, unwrapped [rad]
  std::vector<Eigen::Vector3d> keyframe_root_T_;  ///< (K) T_A, y = 0 [m]
};

/// R_WA0: archive (+y up, facing +z) to world (+z up, facing +x). The one Y-up -> Z-up rotation.
Eigen::Matrix3d ArchiveToWorldRotation();

}  // namespace foresight::sim
