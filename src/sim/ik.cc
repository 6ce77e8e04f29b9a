// Damped-least-squares IK (ik.h).
#include "foresight/sim/ik.h"

#include <Eigen/Dense>
#include <cmath>

#include "foresight/predictor/error.h"
#include "foresight/sim/mujoco_eigen.h"

namespace foresight::sim {

bool IkOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "IkOptions::" + message;
    return false;
  };
  if (max_iterations < 1) return fail("max_iterations < 1");
  if (!(damping >= 0)) return fail("damping < 0");
  if (!(position_tolerance > 0)) return fail("position_tolerance <= 0");
  if (!(max_step > 0)) return fail("max_step <= 0");
  if (!(axis_weight >= 0)) return fail("axis_weight < 0");
  return true;
}

IkResult SolveTcpPositionIk(const Scene& scene, mjData* scratch, const Eigen::Vector3d& p_WT_target,
                            const PandaVector& q_seed, const IkOptions& options) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  FORESIGHT_THROW_UNLESS(scratch != nullptr);
  const mjModel* m = scene.model();
  const SceneIndex& index = scene.index();
  const PandaFacts& f = Panda();
  const int site = index.robot_tcp_site;
  Eigen::Matrix<mjtNum, 3, Eigen::Dynamic, Eigen::RowMajor> jacp(3, m->nv), jacr(3, m->nv);
  IkResult result;
  PandaVector q = q_seed.cwiseMax(f.q_min).cwiseMin(f.q_max);
  auto evaluate = [&](const PandaVector& q_eval, Eigen::Vector3d* e_pos, Eigen::Vector3d* z_T) {
    for (int i = 0; i < kPandaNumJoints; ++i) scratch->qpos[index.robot_qpos[i]] = q_eval[i];
    mj_kinematics(m, scratch);
    mj_comPos(m, scratch);  // mj_jacSite needs subtree_com and cdof
    *e_pos = p_WT_target - PositionFromMj(scratch->site_xpos + 3 * site);
    *z_T = RotationFromMjMat(scratch->site_xmat + 9 * site).col(2);
  };
  Eigen::Vector3d e_pos, z_T;
  const Eigen::Vector3d z_goal = -Eigen::Vector3d::UnitZ();
  for (int it = 0; it < options.max_iterations; ++it) {
    evaluate(q, &e_pos, &z_T);
    result.iterations = it;
    const bool axis_ok =
        !options.tool_axis_down || std::acos(std::clamp(z_T.dot(z_goal), -1.0, 1.0)) < 1e-3;
    if (e_pos.norm() <= options.position_tolerance && axis_ok) break;
    mj_jacSite(m, scratch, jacp.data(), jacr.data(), site);
    const int rows = options.tool_axis_down ? 5 : 3;
    Eigen::MatrixXd J(rows, kPandaNumJoints);
    Eigen::VectorXd e(rows);
    for (int i = 0; i < kPandaNumJoints; ++i) J.block<3, 1>(0, i) = jacp.col(index.robot_dof[i]);
    e.head<3>() = e_pos;
    if (options.tool_axis_down) {
      // omega = z_T x z_goal turns z_T toward z_goal; only the two components orthogonal to z_T
      // matter (spin about the tool axis is free).
      Eigen::Vector3d b1 = z_T.unitOrthogonal(), b2 = z_T.cross(b1);
      const Eigen::Vector3d omega = z_T.cross(z_goal);
      for (int i = 0; i < kPandaNumJoints; ++i) {
        const Eigen::Vector3d jr = jacr.col(index.robot_dof[i]);
        J(3, i) = options.axis_weight * b1.dot(jr);
        J(4, i) = options.axis_weight * b2.dot(jr);
      }
      e(3) = options.axis_weight * b1.dot(omega);
      e(4) = options.axis_weight * b2.dot(omega);
    }
    const Eigen::MatrixXd A = J * J.transpose() + options.damping * options.damping *
                                                      Eigen::MatrixXd::Identity(rows, rows);
    PandaVector dq = J.transpose() * A.ldlt().solve(e);
    const double step = dq.cwiseAbs().maxCoeff();
    if (step > options.max_step) dq *= options.max_step / step;
    q = (q + dq).cwiseMax(f.q_min).cwiseMin(f.q_max);
  }
  evaluate(q, &e_pos, &z_T);
  result.q = q;
  result.position_error = e_pos.norm();
  result.axis_error = std::acos(std::clamp(z_T.dot(z_goal), -1.0, 1.0));
  result.converged = result.position_error <= options.position_tolerance;
  return result;
}

}  // namespace foresight::sim
