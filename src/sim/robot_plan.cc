// Implementation of foresight/sim/robot_plan.h.
#include "foresight/sim/robot_plan.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "foresight/predictor/error.h"

namespace foresight::sim {

namespace {

// Path-time step of the finite difference that gives dp/ds [s]. The trajectory is a quintic
// or trapezoid in s: 1e-4 s keeps the truncation error below 1e-6 m/s at these accelerations.
constexpr double kPathSpeedStep = 1e-4;

}  // namespace

RobotCapsuleModel::RobotCapsuleModel(const Eigen::Isometry3d& X_WR) : X_WR_(X_WR) {}

void RobotCapsuleModel::CalcCapsules(const PandaVector& q, std::vector<Capsule>* capsules) const {
  const auto X_RL = CalcPandaLinkPoses(q);
  const auto& table = PandaCapsules();
  capsules->resize(table.size());
  for (size_t i = 0; i < table.size(); ++i) {
    const Eigen::Isometry3d X_WL = X_WR_ * X_RL[table[i].link];
    (*capsules)[i] = Capsule{X_WL * table[i].p0_L, X_WL * table[i].p1_L, table[i].radius};
  }
}

Eigen::Vector3d RobotCapsuleModel::CalcTcpPosition(const PandaVector& q) const {
  return X_WR_ * CalcPandaTcpPosition(q);
}

PlanPreview::PlanPreview(const Trajectory& trajectory, const RobotCapsuleModel& model)
    : trajectory_(&trajectory), model_(&model) {
  FORESIGHT_THROW_UNLESS(trajectory.num_joints() == kPandaNumJoints,
                         "the plan has " + std::to_string(trajectory.num_joints()) +
                             " joints; the capsule model is the Panda's 7");
}

void PlanPreview::CalcCapsules(double s, std::vector<Capsule>* capsules) const {
  const PandaVector q = trajectory_->CalcPosition(s);
  model_->CalcCapsules(q, capsules);
}

void PlanPreview::CalcCapsuleMotion(double s, std::vector<Capsule>* capsules,
                                    std::vector<CapsuleVelocity>* velocities) const {
  thread_local std::vector<Capsule> ahead;
  CalcCapsules(s, capsules);
  CalcCapsules(s + kPathSpeedStep, &ahead);
  velocities->resize(capsules->size());
  for (size_t i = 0; i < capsules->size(); ++i) {
    (*velocities)[i] = CapsuleVelocity{(ahead[i].p0 - (*capsules)[i].p0) / kPathSpeedStep,
                                       (ahead[i].p1 - (*capsules)[i].p1) / kPathSpeedStep};
  }
}

double PlanPreview::CalcMaxPointPathSpeed(double s) const {
  thread_local std::vector<Capsule> capsules;
  thread_local std::vector<CapsuleVelocity> velocities;
  CalcCapsuleMotion(s, &capsules, &velocities);
  double speed = 0.0;
  for (const CapsuleVelocity& v : velocities) speed = std::max({speed, v.v0.norm(), v.v1.norm()});
  return speed;
}

RetimedPlan PlanPreview::Retime(double alpha_target, double dt, int num_samples) const {
  FORESIGHT_THROW_UNLESS(dt > 0.0 && num_samples >= 1);
  FORESIGHT_THROW_UNLESS(alpha_target >= 0.0 && alpha_target <= 1.0,
                         "alpha_target = " + std::to_string(alpha_target));
  RetimedPlan plan;
  plan.alpha_target = alpha_target;
  plan.dt = dt;
  plan.path_time.resize(num_samples);
  plan.alpha.resize(num_samples);
  const double up = trajectory_->options().max_alpha_increase_rate;
  const double down = trajectory_->CalcMaxSpeedScaleDecreaseRate();
  double s = trajectory_->path_time();
  double alpha = trajectory_->path_speed();
  // alpha(t) is piecewise linear (a ramp to the target, then constant): integrate each
  // interval exactly.
  for (int k = 0; k < num_samples; ++k) {
    plan.path_time[k] = s;
    plan.alpha[k] = alpha;
    const double rate = alpha_target > alpha ? up : down;
    const double t_ramp =
        std::isfinite(rate) && rate > 0.0 ? std::abs(alpha_target - alpha) / rate : 0.0;
    if (t_ramp >= dt) {
      const double next = alpha + (alpha_target > alpha ? rate : -rate) * dt;
      s += 0.5 * (alpha + next) * dt;
      alpha = next;
    } else {
      s += 0.5 * (alpha + alpha_target) * t_ramp + alpha_target * (dt - t_ramp);
      alpha = alpha_target;
    }
  }
  return plan;
}

bool IsWithinJointLimits(const PandaVector& q) {
  const PandaFacts& f = Panda();
  return (q.array() >= f.q_min.array()).all() && (q.array() <= f.q_max.array()).all();
}

std::optional<PandaVector> SolveTcpIkOwnFk(const RobotCapsuleModel& model,
                                           const Eigen::Vector3d& p_WT_target,
                                           const PandaVector& q_seed, double tolerance) {
  const PandaFacts& f = Panda();
  constexpr int kIterations = 100;
  constexpr double kDamping = 0.02;       // [m], regularises near singularities
  constexpr double kMaxStep = 0.2;        // [rad] per iteration
  constexpr double kJacobianStep = 1e-6;  // [rad]
  PandaVector q = q_seed.cwiseMax(f.q_min).cwiseMin(f.q_max);
  for (int it = 0; it < kIterations; ++it) {
    const Eigen::Vector3d p = model.CalcTcpPosition(q);
    const Eigen::Vector3d e = p_WT_target - p;
    if (e.norm() <= tolerance) return q;
    Eigen::Matrix<double, 3, kPandaNumJoints> J;
    for (int j = 0; j < kPandaNumJoints; ++j) {
      PandaVector qj = q;
      qj[j] += kJacobianStep;
      J.col(j) = (model.CalcTcpPosition(qj) - p) / kJacobianStep;
    }
    const Eigen::Matrix3d A = J * J.transpose() + kDamping * kDamping * Eigen::Matrix3d::Identity();
    PandaVector dq = J.transpose() * A.ldlt().solve(e);
    const double n = dq.cwiseAbs().maxCoeff();
    if (n > kMaxStep) dq *= kMaxStep / n;
    q = (q + dq).cwiseMax(f.q_min).cwiseMin(f.q_max);
  }
  if ((p_WT_target - model.CalcTcpPosition(q)).norm() <= tolerance) return q;
  return std::nullopt;
}

}  // namespace foresight::sim
