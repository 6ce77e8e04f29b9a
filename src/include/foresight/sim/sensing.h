// The position noise of what the predictor and the controller observe of the person (issue 11;
// scenario sensing.position_noise): every observed 25 Hz keyframe k has its joint positions
// offset by n_jk ~ N(0, sd^2 I3), the same offsets whoever asks (the controller's current
// geometry, the constant-velocity extrapolation, the GP's root poses), drawn from (seed, k) only,
// so a prefetched forecast on another thread sees the same observation. The root joint's
// offset moves the root pose X_WH too. The metrics never see it: they use the truth.
//
//   const ObservationNoise noise(scenario.sensing.position_noise, scenario.seed);
//   replay.CalcKeyframePose(k, &pose);
//   noise.Apply(k, &pose);   // pose is now what the tracker reported for keyframe k
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "foresight/sim/replay.h"

namespace foresight::sim {

class ObservationNoise {
 public:
  /// @param[in] sd per-axis standard deviation [m], >= 0 (0: no noise)
  /// @throws std::invalid_argument if sd is negative or not finite
  ObservationNoise(double sd, std::uint64_t seed);

  bool empty() const { return sd_ == 0.0; }
  double sd() const { return sd_; }
  /// The (3 x 32) offsets of keyframe k [m] (zero without noise).
  Eigen::Matrix3Xd Offsets(int keyframe) const;
  /// The root joint's offset of keyframe k, Offsets(k).col(0), without drawing the others (the
  /// GP's observed root poses need only it).
  Eigen::Vector3d RootOffset(int keyframe) const;
  /// Adds keyframe k's offsets to pose->p_WJ, and the root joint's to pose->X_WH's translation.
  void Apply(int keyframe, HumanPose* pose) const;

 private:
  std::uint64_t StreamSeed(int keyframe) const;

  double sd_;
  std::uint64_t seed_;
};

}  // namespace foresight::sim
