// The replayed person as MuJoCo geometry: one mocap body per bone of the H3.6M skeleton
// (safety.md 8.1a), each carrying the capsule (or sphere) of its body part with the radii of
// safety.md 1.2. The MJCF is generated from the skeleton table, so capsule lengths are bone
// lengths.
//
// Frames: a bone P -> J lives in the frame of its parent joint P; its capsule runs from P's origin
// to p_PJ (the bone offset, expressed in P, archive axes). The mocap body of the bone is posed at
// X_WP each step by the replay (replay.h), which is where the archive's Y-up meets MuJoCo's Z-up.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "foresight/predictor/skeleton.h"

namespace foresight::sim {

/// One rigid piece of the human model.
struct HumanBone {
  std::string name;  ///< e.g. "left_forearm"; MuJoCo body "human_<name>", geom "human_<name>_geom"
  int parent_joint;  ///< P: the H3.6M joint whose frame carries the geom
  int child_joint;   ///< J: the capsule runs P -> J; J == P makes a sphere on P
  double radius;     ///< [m], safety.md 1.2
  std::string part;  ///< body part of safety.md 1.2 ("head", "torso", "upper_arm", ...)
};

/// The 19 bones of the human model: head (Neck -> Head capsule), torso (Spine -> Spine1 -> Neck),
/// shoulders and pelvis, upper arms, forearms, hand spheres, thighs, shanks and feet.
const std::vector<HumanBone>& HumanBones();

struct HumanoidMjcfOptions {
  std::string rgba = "0.85 0.62 0.45 1";
  int contype = 4;      ///< collision bits (scene.h): the human touches only the robot
  int conaffinity = 2;  ///< collides with robot geoms
  /// Contact softness against the robot (MJCF solref / solimp; solmix makes these win). A
  /// replayed person cannot yield, so a stiff contact would shove the robot without bound.
  std::string solref = "0.05 1";
  std::string solimp = "0.8 0.95 0.01";
  /// Where the rest pose stands (hips) before the replay moves it: away from the robot [m].
  Eigen::Vector3d p_WH{1.6, 0.0, 0.95};
};

/// The <body> elements (children of <worldbody>), posed in the rest configuration standing at
/// options.p_WH, facing +x; the replay moves them every step.
std::string MakeHumanoidMjcf(const Skeleton& skeleton, const HumanoidMjcfOptions& options = {});

}  // namespace foresight::sim
