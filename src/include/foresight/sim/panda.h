// The Franka Emika Panda as numbers (safety.md 9.1) and as our own capsule MJCF.
//
// Frames: R the robot base (link 0), L_i the modified-DH (Craig) frame of link i = 1..7, F the
// flange, E the hand/end-effector frame (F rotated by -pi/4 about z) and T the tool centre point
// (0.1034 m along z_E). Joint i turns about z of L_i. The DH transform of link i from link i-1 is
//   X_{L(i-1) L(i)} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(q_i) TransZ(d_i).
// The MJCF below is generated from the same table, so our FK and MuJoCo's body poses agree.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

namespace foresight::sim {

inline constexpr int kPandaNumJoints = 7;
using PandaVector = Eigen::Matrix<double, kPandaNumJoints, 1>;

/// One modified-DH row: a_{i-1} [m], d_i [m], alpha_{i-1} [rad].
struct DhRow {
  double a = 0.0;
  double d = 0.0;
  double alpha = 0.0;
};

/// Published Panda facts (safety.md 9.1). Arrays index joints/links 1..7 as 0..6.
struct PandaFacts {
  std::array<DhRow, kPandaNumJoints> dh;  ///< rows 1..7
  DhRow flange;                           ///< flange row: d = 0.107
  PandaVector q_min, q_max;               ///< joint limits [rad]
  PandaVector dq_max;                     ///< joint speed limits [rad/s]
  PandaVector ddq_max;                    ///< joint acceleration limits [rad/s^2]
  PandaVector tau_max;                    ///< joint torque limits [N m]
  PandaVector link_mass;                  ///< link masses 1..7 [kg]
  double hand_mass = 0.73;                ///< [kg]
  double tcp_offset = 0.1034;             ///< TCP along z_E from the flange [m]
  double hand_yaw = -0.7853981633974483;  ///< E = F rotated by this about z_F [rad]
  PandaVector q_ready;                    ///< a comfortable start pose inside the limits [rad]
};

/// The table of safety.md 9.1.
const PandaFacts& Panda();

/// One capsule of the robot's collision/separation model, fixed in a link frame.
struct RobotCapsule {
  std::string name;  ///< unique, e.g. "link4_a" (also the MuJoCo geom name with prefix "panda_")
  int link = 0;      ///< 0 base R, 1..7 the links, 8 the hand E
  Eigen::Vector3d p0_L, p1_L;  ///< segment end points in the link frame [m]
  double radius = 0.07;        ///< [m]
};

/// The capsules of our Panda model (r 0.06-0.08 m, safety.md 9.1), segments between successive
/// joint origins where the DH geometry has them.
const std::vector<RobotCapsule>& PandaCapsules();

/// Number of link frames CalcPandaLinkPoses returns: R, L1..L7, E (9).
inline constexpr int kPandaNumLinkFrames = 9;
/// Name of link frame i: "link0" .. "link7", "hand".
std::string PandaLinkName(int link);

/// Our own modified-DH forward kinematics. Returns X_RL for L = R, L1..L7, E (hand frame) in the
/// base frame R. q [rad] need not be inside the limits.
std::array<Eigen::Isometry3d, kPandaNumLinkFrames> CalcPandaLinkPoses(const PandaVector& q);
/// X_RF, the flange pose in R.
Eigen::Isometry3d CalcPandaFlangePose(const PandaVector& q);
/// p_RT, the tool centre point in R [m].
Eigen::Vector3d CalcPandaTcpPosition(const PandaVector& q);

/// Gains of the generated joint actuators: a position servo plus a velocity servo per joint
/// (force = kp (q_cmd - q) + kv (dq_cmd - dq)), and gravity compensation done by the caller.
struct PandaMjcfOptions {
  PandaVector kp = (PandaVector() << 4000, 4000, 3000, 3000, 1000, 1000, 500).finished();
  PandaVector kv = (PandaVector() << 400, 400, 300, 300, 100, 100, 50).finished();
  double damping = 1.0;   ///< joint damping [N m s/rad]
  double armature = 0.1;  ///< reflected rotor inertia per joint [kg m^2]
  std::string rgba = "0.92 0.92 0.95 1";
  int contype = 2;      ///< collision bits of robot geoms (scene.h)
  int conaffinity = 4;  ///< collides with the human only
  /// False with *error naming the first bad field.
  bool IsValid(std::string* error) const;
};

/// The <body> tree of the Panda (names "panda_link0".."panda_link7", "panda_hand", joints
/// "panda_joint1..7", site "panda_tcp"), its base at p_WR with yaw about z [rad], for inclusion
/// in <worldbody>. Needs <compiler autolimits="true" angle="radian"/>.
std::string MakePandaBodyMjcf(const Eigen::Vector3d& p_WR, double yaw_WR,
                              const PandaMjcfOptions& options);
/// The <actuator> children: "panda_pos1..7" (position) and "panda_vel1..7" (velocity).
std::string MakePandaActuatorMjcf(const PandaMjcfOptions& options);

}  // namespace foresight::sim
