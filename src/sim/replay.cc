// Kinematic replay (replay.h).
#include "foresight/sim/replay.h"

#include <cmath>

#include "foresight/predictor/error.h"
#include "foresight/predictor/root_trajectory.h"
#include "foresight/predictor/rotation.h"
#include "foresight/sim/humanoid.h"
#include "foresight/sim/mujoco_eigen.h"
#include "foresight/sim/scene.h"

namespace foresight::sim {
namespace {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

Matrix3d RotY(double angle) {
  return Eigen::AngleAxisd(angle, Vector3d::UnitY()).toRotationMatrix();
}

}  // namespace

Matrix3d ArchiveToWorldRotation() {
  Matrix3d R_WA0;
  R_WA0 << 0, 0, 1,  //
      1, 0, 0,       //
      0, 1, 0;
  return R_WA0;
}

bool ReplayOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "ReplayOptions::" + message;
    return false;
  };
  if (!position.allFinite()) return fail("position is not finite");
  if (!std::isfinite(yaw)) return fail("yaw is not finite");
  if (!(foot_clearance >= 0 && foot_clearance < 0.5)) return fail("foot_clearance not in [0, 0.5)");
  return true;
}

HumanReplay::HumanReplay(const Motion& motion, int start_frame, double duration,
                         const ReplayOptions& options)
    : options_(options), duration_(duration) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  FORESIGHT_THROW_UNLESS(start_frame >= 0, "start_frame must be >= 0");
  FORESIGHT_THROW_UNLESS(duration > 0 && std::isfinite(duration), "duration must be > 0");
  FORESIGHT_THROW_UNLESS(motion.values.rows() == kArchiveValuesPerFrame, "expected 99 values");
  const int num_keyframes = static_cast<int>(std::ceil(duration / kKeyframeDt - 1e-9)) + 1;
  const int last_frame = start_frame + 2 * (num_keyframes - 1);
  if (last_frame >= motion.num_frames()) {
    throw InputError(motion.id.ToString(), 0,
                     "recording has " + std::to_string(motion.num_frames()) +
                         " frames; replaying " + std::to_string(duration) + " s from frame " +
                         std::to_string(start_frame) + " needs frame " +
                         std::to_string(last_frame));
  }
  // Root motion at 50 Hz from the start frame; the clip starts at G = I, T = 0.
  const RootTrajectory root = IntegrateRootTrajectory(motion.values, start_frame, last_frame);
  for (int f = start_frame; f <= last_frame; f += 2) {
    // The archive's Rodrigues matrices (with their float32 epsilon) are kept as they are for
    // keyframes, so keyframe poses equal the predictor's FK; interpolation uses the normalised
    // quaternions (rigid bones in between).
    std::array<Matrix3d, kNumJoints> R_PJ;
    std::array<Quaterniond, kNumJoints> q_PJ;
    R_PJ[0] = Matrix3d::Identity();
    q_PJ[0] = Quaterniond::Identity();
    for (int j = 1; j < kNumJoints; ++j) {
      R_PJ[j] = ExpmapToRotation(motion.values.col(f).segment<3>(3 + 3 * j));
      q_PJ[j] = Quaterniond(R_PJ[j]).normalized();
    }
    keyframe_R_PJ_.push_back(R_PJ);
    keyframe_q_PJ_.push_back(q_PJ);
    if (options.apply_root_motion) {
      const int i = f - start_frame;
      keyframe_heading_.push_back(root.heading[i]);
      keyframe_root_T_.push_back(Vector3d(root.position[i].x(), 0.0, root.position[i].y()));
    } else {
      keyframe_heading_.push_back(0.0);
      keyframe_root_T_.push_back(Vector3d::Zero());
    }
  }
  // Hip height from the start pose: lowest foot joint (feet, toes, toe ends) at foot_clearance.
  HumanPose pose;
  CalcKeyframePose(0, &pose);
  double min_z = pose.p_WJ(2, 3);
  for (int j : {3, 4, 5, 8, 9, 10}) min_z = std::min(min_z, pose.p_WJ(2, j));
  hip_height_ = options.foot_clearance - (min_z - options.position.z());
}

void HumanReplay::CalcPoseFrom(const std::array<Matrix3d, kNumJoints>& R_PJ, double heading,
                               const Vector3d& T_A, double t, HumanPose* pose) const {
  const Skeleton& skeleton = H36mSkeleton();
  // Scratch per thread: the const methods stay safe to call from several threads (the run
  // loop computes the next forecast, which reads the replay, beside the simulation).
  thread_local KinematicsData fk(skeleton);
  CalcForwardKinematics(skeleton, R_PJ, KinematicsOptions{}, &fk);
  // X_WA = Trans(position + hip_height z) RotZ(yaw) R_WA0; X_AH = [RotY(heading), T_A].
  const Matrix3d R_WA = Eigen::AngleAxisd(options_.yaw, Vector3d::UnitZ()).toRotationMatrix() *
                        ArchiveToWorldRotation();
  const Vector3d p_WA = options_.position + Vector3d(0, 0, hip_height_);
  pose->t = t;
  pose->X_WH.linear() = R_WA * RotY(heading);
  pose->X_WH.translation() = p_WA + R_WA * T_A;
  const Matrix3d& R_WH = pose->X_WH.linear();
  pose->p_WJ = (R_WH * fk.p_HJ).colwise() + pose->X_WH.translation();
  for (int j = 0; j < kNumJoints; ++j) pose->R_WJ[j] = R_WH * fk.R_HJ[j];
}

void HumanReplay::CalcKeyframePose(int k, HumanPose* pose) const {
  FORESIGHT_THROW_UNLESS(k >= 0 && k < num_keyframes());
  CalcPoseFrom(keyframe_R_PJ_[k], keyframe_heading_[k], keyframe_root_T_[k], k * kKeyframeDt, pose);
}

void HumanReplay::CalcPose(double t, HumanPose* pose) const {
  const double clamped = std::clamp(t, 0.0, duration_);
  const double x = clamped / kKeyframeDt;
  const int k = std::min(static_cast<int>(std::floor(x)), num_keyframes() - 2);
  const double u = std::clamp(x - k, 0.0, 1.0);
  if (num_keyframes() < 2 || u == 0.0) {
    CalcKeyframePose(std::max(k, 0), pose);
    pose->t = clamped;
    return;
  }
  std::array<Matrix3d, kNumJoints> R_PJ;
  for (int j = 0; j < kNumJoints; ++j) {
    R_PJ[j] = keyframe_q_PJ_[k][j].slerp(u, keyframe_q_PJ_[k + 1][j]).toRotationMatrix();
  }
  const double heading = (1 - u) * keyframe_heading_[k] + u * keyframe_heading_[k + 1];
  const Vector3d T_A = (1 - u) * keyframe_root_T_[k] + u * keyframe_root_T_[k + 1];
  CalcPoseFrom(R_PJ, heading, T_A, clamped, pose);
}

std::vector<Matrix3d> HumanReplay::KeyframeRotations(int k) const {
  FORESIGHT_THROW_UNLESS(k >= 0 && k < num_keyframes());
  return std::vector<Matrix3d>(keyframe_R_PJ_[k].begin(), keyframe_R_PJ_[k].end());
}

void HumanReplay::ApplyToMocap(const Scene& scene, const HumanPose& pose, mjData* d) {
  const auto& bones = HumanBones();
  for (size_t i = 0; i < bones.size(); ++i) {
    const int mocap = scene.index().human_bone_mocap[i];
    const int P = bones[i].parent_joint;
    PositionToMj(pose.p_WJ.col(P), d->mocap_pos + 3 * mocap);
    QuaternionToMj(Quaterniond(pose.R_WJ[P]).normalized(), d->mocap_quat + 4 * mocap);
  }
}

}  // namespace foresight::sim
