// The 32-joint Human3.6M skeleton (evaluation.md section 3): names, parents, bone offsets, and
// the joint sets every metric and model refers to.
//
// Frames: J a joint, P its parent, H the human root (Hips). The archive's axes are kept here:
// +y up, joint 1 (RightUpLeg) at x = -0.1329 m. Offsets are converted from the table's mm to m
// once, in skeleton.cc. The Y-up to Z-up change for MuJoCo happens in the simulation, not here.
#pragma once

#include <Eigen/Core>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace foresight {

inline constexpr int kNumJoints = 32;

/// Constant description of the H3.6M skeleton, shared by all sequences.
struct Skeleton {
  std::vector<std::string> name;  ///< (32) joint names ("Hips", "RightUpLeg", ..., "Site")
  std::vector<int> parent;        ///< (32) parent P of each joint J, -1 for the root; parent < J
  Eigen::Matrix3Xd p_PJ;          ///< (3 x 32) J's origin from P's origin, expressed in P [m]

  int num_joints() const { return static_cast<int>(parent.size()); }
};

/// The H3.6M skeleton with the fixed offsets of evaluation.md section 3 (shared by MA, MO, HT).
const Skeleton& H36mSkeleton();

/// The 16 joints kept in every position metric, in this order:
/// [1, 2, 3, 6, 7, 8, 12, 13, 14, 15, 17, 18, 19, 25, 26, 27].
std::span<const int> KeptJoints();
/// The 16 joints ignored in position metrics: {0, 4, 5, 9, 10, 11, 16, 20, 21, 22, 23, 24, 28,
/// 29, 30, 31}.
std::span<const int> IgnoredJoints();
/// The 12 static joints (identity rotation): {0, 5, 10, 15, 20, 21, 22, 23, 28, 29, 30, 31}.
std::span<const int> StaticJoints();
/// The 20 dynamic joints: [1,2,3,4,6,7,8,9,11,12,13,14,16,17,18,19,24,25,26,27].
std::span<const int> DynamicJoints();
/// The 6 one-DoF joints (rotation about x only): [2, 4, 7, 9, 18, 26].
std::span<const int> OneAxisJoints();
/// Left/right joint pairs (left id, right id), e.g. (6, 1) LeftUpLeg/RightUpLeg.
std::span<const std::pair<int, int>> LeftRightPairs();

}  // namespace foresight
