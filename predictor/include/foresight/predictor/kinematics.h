// Forward kinematics of the H3.6M skeleton (evaluation.md section 4), in column-vector form:
// G_0 = R_0 (identity by default), p_0 = 0; for J = 1..31 in index order
// p_HJ = p_HP + G_P p_PJ and G_J = G_P R_PJ. Positions are in metres, in the root frame H with the
// archive's axes (+y up).
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "foresight/predictor/skeleton.h"

namespace foresight {

struct KinematicsOptions {
  /// Use the root joint's rotation R_0. False (the evaluation protocol): R_0 = I, so joints 1 and
  /// 6 sit at fixed points. The archive's root values are per-frame increments, not a heading.
  bool apply_root_rotation = false;
};

/// Workspace and result, sized once from a skeleton.
struct KinematicsData {
  explicit KinematicsData(const Skeleton& skeleton);
  std::vector<Eigen::Matrix3d> R_HJ;  ///< (32) orientation of each joint J in H
  Eigen::Matrix3Xd p_HJ;              ///< (3 x 32) J's origin in H [m]
};

/// Computes R_HJ and p_HJ from the local joint rotations R_PJ (32, R_PJ[0] is the root's).
/// @throws std::invalid_argument if R_PJ.size() != skeleton.num_joints() or data is mis-sized.
void CalcForwardKinematics(const Skeleton& skeleton, std::span<const Eigen::Matrix3d> R_PJ,
                           const KinematicsOptions& options, KinematicsData* data);

/// Convenience for one archive frame: values (99) = root translation increment (3, ignored) and
/// 32 exp-maps r_PJ [rad]. Returns p_HJ (3 x 32) [m].
/// @throws std::invalid_argument if values.size() != 99.
Eigen::Matrix3Xd CalcJointPositionsFromArchiveFrame(const Skeleton& skeleton,
                                                    const Eigen::Ref<const Eigen::VectorXd>& values,
                                                    const KinematicsOptions& options = {});

}  // namespace foresight
