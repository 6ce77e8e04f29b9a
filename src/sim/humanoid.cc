// The human bone table (safety.md 1.2 radii) and its generated mocap MJCF.
#include "foresight/sim/humanoid.h"

#include <sstream>

#include "foresight/predictor/error.h"
#include "mjcf_util.h"

namespace foresight::sim {
namespace {

std::vector<HumanBone> MakeHumanBones() {
  // H3.6M ids (evaluation.md section 3): 0 Hips, 1/6 Up(Leg), 2/7 Leg, 3/8 Foot, 4/9 ToeBase,
  // 11 Spine, 12 Spine1, 13 Neck, 14 Head, 16/24 Shoulder, 17/25 Arm, 18/26 ForeArm, 19/27 Hand.
  // The torso Hips -> Neck is split at Spine1 so that each piece is one rigid bone; bone 0 -> 11 is
  // 0.1 mm long and left out. Pelvis and clavicle bones are not in safety.md 1.2 (the torso radius
  // covers them); they are here so that the figure reads as a person, with small radii.
  return {
      {"torso_lower", 11, 12, 0.22, "torso"},
      {"torso_upper", 12, 13, 0.22, "torso"},
      {"head", 13, 14, 0.12, "head"},
      {"right_hip", 0, 1, 0.09, "pelvis"},
      {"left_hip", 0, 6, 0.09, "pelvis"},
      {"right_thigh", 1, 2, 0.09, "thigh"},
      {"right_shank", 2, 3, 0.07, "shank"},
      {"right_foot", 3, 4, 0.06, "foot"},
      {"left_thigh", 6, 7, 0.09, "thigh"},
      {"left_shank", 7, 8, 0.07, "shank"},
      {"left_foot", 8, 9, 0.06, "foot"},
      {"left_clavicle", 16, 17, 0.07, "clavicle"},
      {"left_upper_arm", 17, 18, 0.10, "upper_arm"},
      {"left_forearm", 18, 19, 0.066, "forearm"},
      {"left_hand", 19, 19, 0.10, "hand"},
      {"right_clavicle", 24, 25, 0.07, "clavicle"},
      {"right_upper_arm", 25, 26, 0.10, "upper_arm"},
      {"right_forearm", 26, 27, 0.066, "forearm"},
      {"right_hand", 27, 27, 0.10, "hand"},
  };
}

}  // namespace

const std::vector<HumanBone>& HumanBones() {
  static const std::vector<HumanBone> bones = MakeHumanBones();
  return bones;
}

std::string MakeHumanoidMjcf(const Skeleton& skeleton, const HumanoidMjcfOptions& options) {
  using internal::FromTo;
  using internal::Num;
  using internal::Quat;
  using internal::Vec;
  FORESIGHT_THROW_UNLESS(skeleton.num_joints() == kNumJoints, "expected the 32-joint skeleton");
  // Rest pose (all R_PJ = I) in H, then placed upright at options.p_WH: the same archive-to-world
  // rotation as replay.h (archive +y up -> world +z, archive +z forward -> world +x).
  Eigen::Matrix3Xd p_HJ = Eigen::Matrix3Xd::Zero(3, kNumJoints);
  for (int j = 1; j < kNumJoints; ++j)
    p_HJ.col(j) = p_HJ.col(skeleton.parent[j]) + skeleton.p_PJ.col(j);
  Eigen::Matrix3d R_WH;
  R_WH << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  const Eigen::Vector3d& p_WH = options.p_WH;
  std::ostringstream out;
  for (const HumanBone& bone : HumanBones()) {
    const Eigen::Vector3d p_WP = p_WH + R_WH * p_HJ.col(bone.parent_joint);
    out << "<body name=\"human_" << bone.name << "\" mocap=\"true\" pos=\"" << Vec(p_WP)
        << "\" quat=\"" << Quat(R_WH) << "\">\n";
    out << "  <geom name=\"human_" << bone.name << "_geom\" ";
    if (bone.child_joint == bone.parent_joint) {
      out << "type=\"sphere\" size=\"" << Num(bone.radius) << "\"";
    } else {
      // p_PJ: the child's offset in P, which is exactly this bone's length and direction.
      out << "type=\"capsule\" fromto=\""
          << FromTo(Eigen::Vector3d::Zero(), skeleton.p_PJ.col(bone.child_joint)) << "\" size=\""
          << Num(bone.radius) << "\"";
    }
    out << " contype=\"" << options.contype << "\" conaffinity=\"" << options.conaffinity
        << "\" solref=\"" << options.solref << "\" solimp=\"" << options.solimp
        << "\" solmix=\"1000"
        << "\" rgba=\"" << options.rgba << "\" group=\"1\"/>\n</body>\n";
  }
  return out.str();
}

}  // namespace foresight::sim
