// Implementation of foresight/predictor/motion_transform.h.
#include "foresight/predictor/motion_transform.h"

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "foresight/predictor/rotation.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {

namespace {

// Archive layout: root position (3), then one expmap per joint (32 x 3), joint 0 the root.
constexpr int kRootPosition = 0;
int RotationOffset(int joint) { return 3 + 3 * joint; }

}  // namespace

Motion WarpMotion(const Motion& motion, double speed) {
  if (!(speed >= 0.25 && speed <= 4.0)) {
    throw std::invalid_argument("WarpMotion: speed " + std::to_string(speed) +
                                " is not in [0.25, 4]");
  }
  const int T = motion.num_frames();
  if (speed == 1.0 || T == 0) return motion;
  // The root channels are per-frame increments in the previous root frame (root_trajectory.h),
  // so they are not resampled as values: the root's poses are integrated, interpolated at the
  // warped times, and differenced again. Joint rotations are absolute and are slerped.
  std::vector<Eigen::Quaterniond> G(T);
  std::vector<Eigen::Vector3d> P(T);
  G[0].setIdentity();
  P[0].setZero();
  for (int f = 1; f < T; ++f) {
    const auto v = motion.values.col(f);
    P[f] = P[f - 1] + G[f - 1] * v.segment<3>(kRootPosition);
    G[f] = (G[f - 1] * Eigen::Quaterniond(ExpmapToRotation(v.segment<3>(RotationOffset(0)))))
               .normalized();
  }
  Motion out;
  out.id = motion.id;
  out.fps = motion.fps;
  const int n = WarpedFrameCount(T, speed);
  out.values.resize(motion.values.rows(), n);
  out.values.col(0) = motion.values.col(0);  // its increment refers to the frame before the clip
  Eigen::Quaterniond G_prev = G[0];
  Eigen::Vector3d P_prev = P[0];
  for (int i = 1; i < n; ++i) {
    const double t = i * speed;
    const int a = std::min(static_cast<int>(std::floor(t + 1e-9)), T - 1);
    const double w = a == T - 1 ? 0.0 : std::max(0.0, t - a);
    const bool on_frame = w < 1e-9;
    const int b = on_frame ? a : a + 1;
    auto v = out.values.col(i);
    for (int j = 1; j < kNumJoints; ++j) {
      const int o = RotationOffset(j);
      if (on_frame) {
        v.segment<3>(o) = motion.values.col(a).segment<3>(o);
        continue;
      }
      const Eigen::Quaterniond qa = ExpmapToQuaternion(motion.values.col(a).segment<3>(o));
      const Eigen::Quaterniond qb = ExpmapToQuaternion(motion.values.col(b).segment<3>(o));
      v.segment<3>(o) = RotationToExpmap(QuaternionToRotation(qa.slerp(w, qb)));
    }
    const Eigen::Quaterniond G_i = on_frame ? G[a] : G[a].slerp(w, G[b]);
    const Eigen::Vector3d P_i = on_frame ? P[a] : ((1.0 - w) * P[a] + w * P[b]).eval();
    v.segment<3>(kRootPosition) = G_prev.conjugate() * (P_i - P_prev);
    v.segment<3>(RotationOffset(0)) =
        RotationToExpmap((G_prev.conjugate() * G_i).normalized().toRotationMatrix());
    G_prev = G_i;
    P_prev = P_i;
  }
  return out;
}

int WarpedFrameCount(int num_frames, double speed) {
  if (num_frames <= 0) return 0;
  return speed == 1.0 ? num_frames
                      : static_cast<int>(std::floor((num_frames - 1) / speed + 1e-9)) + 1;
}

Motion MirrorMotion(const Motion& motion) {
  int mirror[kNumJoints];
  for (int j = 0; j < kNumJoints; ++j) mirror[j] = j;
  for (const auto& [left, right] : LeftRightPairs()) {
    mirror[left] = right;
    mirror[right] = left;
  }
  Motion out = motion;
  for (int f = 0; f < motion.num_frames(); ++f) {
    const auto in = motion.values.col(f);
    auto v = out.values.col(f);
    v(kRootPosition) = -in(kRootPosition);
    for (int j = 0; j < kNumJoints; ++j) {
      const int from = RotationOffset(mirror[j]), to = RotationOffset(j);
      // M exp([r]x) M = exp([-M r]x) for the reflection M = diag(-1, 1, 1) (det M = -1).
      v(to) = in(from);
      v(to + 1) = -in(from + 1);
      v(to + 2) = -in(from + 2);
    }
  }
  return out;
}

}  // namespace foresight
