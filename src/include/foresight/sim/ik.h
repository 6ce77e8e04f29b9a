// Damped-least-squares position IK on MuJoCo's Jacobians, for the robot task's Cartesian
// waypoints. Frames: W the world; T the Panda's tool centre point (site "panda_tcp").
//
// Each iteration solves dq = J^T (J J^T + lambda^2 I)^-1 e for the position error
// e = p_WT_target - p_WT(q) (3 rows from mj_jacSite), optionally stacked with a "tool axis
// points down" error (2 rows of the rotational Jacobian orthogonal to z_T), then clamps q to the
// joint limits. A scratch mjData is used so the simulation state is never touched.
#pragma once

#include <Eigen/Core>
#include <string>

#include "foresight/sim/panda.h"
#include "foresight/sim/scene.h"

namespace foresight::sim {

struct IkOptions {
  int max_iterations = 300;
  double damping = 0.02;             ///< lambda [m]: regularises near singularities
  double position_tolerance = 1e-4;  ///< stop when |e| below this [m]
  double max_step = 0.2;             ///< max |dq| per iteration [rad]
  bool tool_axis_down = true;        ///< also ask z_T = -z_W (top-down grasp)
  double axis_weight = 0.3;          ///< weight of the axis rows against the position rows [m/rad]
  bool IsValid(std::string* error) const;
};

struct IkResult {
  PandaVector q = PandaVector::Zero();  ///< the solution (inside the joint limits) [rad]
  double position_error = 0.0;          ///< |p_WT_target - p_WT(q)| [m]
  double axis_error = 0.0;              ///< angle between z_T and -z_W [rad]
  int iterations = 0;
  bool converged = false;  ///< position_error <= position_tolerance
};

/// Solves for q with the TCP at p_WT_target, starting from q_seed.
/// @param[in] scene the work cell (its model; its mjData is not used)
/// @param[in,out] scratch a mjData of scene's model, overwritten
/// @throws std::invalid_argument if options are invalid or scratch is null
IkResult SolveTcpPositionIk(const Scene& scene, mjData* scratch, const Eigen::Vector3d& p_WT_target,
                            const PandaVector& q_seed, const IkOptions& options = {});

}  // namespace foresight::sim
