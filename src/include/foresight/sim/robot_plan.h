// The robot's plan as the safety controller sees it (safety.md 3.4): the capsules of our own
// Panda FK (no MuJoCo) at any future path time of the task trajectory, the planned link speeds,
// and the re-timing of the plan under a candidate path-speed factor alpha with the
// trajectory's own rate limits. Also the detour candidates of safety.md 5 (TCP via points
// solved by our own damped-least-squares IK).
//
// Frames: W the world, R the robot base (X_WR: translation p_WR, yaw about z_W). Capsules in W
// [m], speeds [m/s], path time s [s] (the trajectory's parameter, advanced by alpha dt).
//
//   const RobotCapsuleModel model(X_WR);
//   const PlanPreview plan(trajectory, model);
//   const RetimedPlan r = plan.Retime(t_now, 0.5, dt, 25);   // 25 samples at dt of alpha = 0.5
//   plan.CalcCapsules(r.path_time[k], &capsules);             // the robot at t_now + k dt
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "foresight/sim/panda.h"
#include "foresight/sim/separation.h"
#include "foresight/sim/ssm.h"
#include "foresight/sim/trajectory.h"

namespace foresight::sim {

/// The Panda's capsules (PandaCapsules()) placed in W by our modified-DH FK. Agrees with the
/// simulated geoms of the same joint positions (a test checks it against MuJoCo).
class RobotCapsuleModel {
 public:
  /// @param[in] X_WR the robot base pose in W
  explicit RobotCapsuleModel(const Eigen::Isometry3d& X_WR = Eigen::Isometry3d::Identity());

  const Eigen::Isometry3d& X_WR() const { return X_WR_; }
  int num_capsules() const { return static_cast<int>(PandaCapsules().size()); }

  /// The capsules at joint positions q, in PandaCapsules() order, in W. `capsules` is resized.
  void CalcCapsules(const PandaVector& q, std::vector<Capsule>* capsules) const;
  /// The tool centre point p_WT [m].
  Eigen::Vector3d CalcTcpPosition(const PandaVector& q) const;

 private:
  Eigen::Isometry3d X_WR_;
};

/// The trajectory's path time and path speed at samples t_0 + k dt, k = 0..n-1, when the
/// commanded alpha is held at a target from t_0 on: alpha moves from the current path speed
/// toward the target at the trajectory's limits (increase max_alpha_increase_rate, decrease
/// the stop model's rate at t_0), exactly as Trajectory::Advance would (to first order).
struct RetimedPlan {
  double alpha_target = 1.0;
  double dt = 0.04;               ///< sample period [s]
  std::vector<double> path_time;  ///< (n) s at sample k [s]
  std::vector<double> alpha;      ///< (n) path speed at sample k [-]
};

/// A read-only view of the task trajectory with the robot's capsule model. Cheap to build
/// every control step; holds references (both must outlive it).
class PlanPreview {
 public:
  PlanPreview(const Trajectory& trajectory, const RobotCapsuleModel& model);

  const Trajectory& trajectory() const { return *trajectory_; }
  const RobotCapsuleModel& model() const { return *model_; }

  /// The robot capsules at path time s (>= the trajectory's current path time), in W.
  void CalcCapsules(double s, std::vector<Capsule>* capsules) const;
  /// The capsules at path time s and their end-point velocities dp/ds [m/s at alpha = 1]
  /// (a forward difference of our FK), resized to the capsule count.
  void CalcCapsuleMotion(double s, std::vector<Capsule>* capsules,
                         std::vector<CapsuleVelocity>* velocities) const;
  /// max over capsule end points of |dp/ds| at path time s [m/s at alpha = 1]. Times alpha it
  /// bounds the planned speed of every axis point: a rigid link's point velocities interpolate
  /// its end points' (ssm.h CapsuleVelocity), so no point of a segment is faster.
  double CalcMaxPointPathSpeed(double s) const;
  /// Re-times the plan: n samples at dt of the time scaling that holds alpha_target.
  RetimedPlan Retime(double alpha_target, double dt, int num_samples) const;

 private:
  const Trajectory* trajectory_;
  const RobotCapsuleModel* model_;
};

/// Damped-least-squares IK on our own FK for a TCP position (orientation free), joint limits
/// enforced by clamping. Returns the solution if |p_WT(q) - target| <= tolerance.
std::optional<PandaVector> SolveTcpIkOwnFk(const RobotCapsuleModel& model,
                                           const Eigen::Vector3d& p_WT_target,
                                           const PandaVector& q_seed, double tolerance = 1e-3);

/// True if q is inside the Panda's joint limits (safety.md 9.1).
bool IsWithinJointLimits(const PandaVector& q);

}  // namespace foresight::sim
