// Implementation of foresight/predictor/kinematics.h (evaluation.md section 4).
#include "foresight/predictor/kinematics.h"

#include <string>

#include "foresight/predictor/error.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/predictor/rotation.h"

namespace foresight {

KinematicsData::KinematicsData(const Skeleton& skeleton)
    : R_HJ(skeleton.num_joints(), Eigen::Matrix3d::Identity()),
      p_HJ(Eigen::Matrix3Xd::Zero(3, skeleton.num_joints())) {}

void CalcForwardKinematics(const Skeleton& skeleton, std::span<const Eigen::Matrix3d> R_PJ,
                           const KinematicsOptions& options, KinematicsData* data) {
  const int n = skeleton.num_joints();
  FORESIGHT_THROW_UNLESS(data != nullptr);
  FORESIGHT_THROW_UNLESS(static_cast<int>(R_PJ.size()) == n,
                         "R_PJ has " + std::to_string(R_PJ.size()) + " rotations, the skeleton " +
                             std::to_string(n) + " joints");
  FORESIGHT_THROW_UNLESS(static_cast<int>(data->R_HJ.size()) == n && data->p_HJ.cols() == n,
                         "KinematicsData was not built from this skeleton");
  FORESIGHT_THROW_UNLESS(n > 0 && skeleton.parent[0] == -1, "joint 0 must be the root");
  data->R_HJ[0] = options.apply_root_rotation ? R_PJ[0] : Eigen::Matrix3d::Identity();
  data->p_HJ.col(0).setZero();
  for (int j = 1; j < n; ++j) {
    const int p = skeleton.parent[j];
    FORESIGHT_DEMAND(p >= 0 && p < j);  // parents come first: one pass in index order suffices
    data->p_HJ.col(j) = data->p_HJ.col(p) + data->R_HJ[p] * skeleton.p_PJ.col(j);
    data->R_HJ[j] = data->R_HJ[p] * R_PJ[j];
  }
}

Eigen::Matrix3Xd CalcJointPositionsFromArchiveFrame(const Skeleton& skeleton,
                                                    const Eigen::Ref<const Eigen::VectorXd>& values,
                                                    const KinematicsOptions& options) {
  FORESIGHT_THROW_UNLESS(values.size() == kArchiveValuesPerFrame,
                         "values has " + std::to_string(values.size()) + " entries, expected 99");
  const int n = skeleton.num_joints();
  FORESIGHT_THROW_UNLESS(3 + 3 * n == kArchiveValuesPerFrame, "skeleton must have 32 joints");
  std::vector<Eigen::Matrix3d> R_PJ(n);
  for (int j = 0; j < n; ++j) {
    R_PJ[j] = ExpmapToRotation(values.segment<3>(3 + 3 * j));
  }
  KinematicsData data(skeleton);
  CalcForwardKinematics(skeleton, R_PJ, options, &data);
  return data.p_HJ;
}

}  // namespace foresight
