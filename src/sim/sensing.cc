// Observation noise (sensing.h).
#include "foresight/sim/sensing.h"

#include <cmath>
#include <string>

#include "foresight/predictor/error.h"
#include "foresight/predictor/random.h"

namespace foresight::sim {

ObservationNoise::ObservationNoise(double sd, std::uint64_t seed) : sd_(sd), seed_(seed) {
  FORESIGHT_THROW_UNLESS(sd >= 0.0 && std::isfinite(sd),
                         "position noise sd = " + std::to_string(sd) + "; must be finite, >= 0");
}

// Its own stream per keyframe: the draws of keyframe k do not depend on which others were asked
// for before (a prefetched forecast, a dropped frame, a stale one held). The root joint (0) takes
// the stream's first three draws.
std::uint64_t ObservationNoise::StreamSeed(int keyframe) const {
  return SplitMix64(SplitMix64(seed_ ^ 0x0b5e0b5eULL) ^ static_cast<std::uint64_t>(keyframe));
}

Eigen::Matrix3Xd ObservationNoise::Offsets(int keyframe) const {
  Eigen::Matrix3Xd n = Eigen::Matrix3Xd::Zero(3, kNumJoints);
  if (empty()) return n;
  NormalRng rng(StreamSeed(keyframe));
  for (int j = 0; j < kNumJoints; ++j) {
    for (int a = 0; a < 3; ++a) n(a, j) = sd_ * rng.Next();
  }
  return n;
}

Eigen::Vector3d ObservationNoise::RootOffset(int keyframe) const {
  if (empty()) return Eigen::Vector3d::Zero();
  NormalRng rng(StreamSeed(keyframe));
  Eigen::Vector3d n;
  for (int a = 0; a < 3; ++a) n(a) = sd_ * rng.Next();
  return n;
}

void ObservationNoise::Apply(int keyframe, HumanPose* pose) const {
  if (empty()) return;
  const Eigen::Matrix3Xd n = Offsets(keyframe);
  pose->p_WJ += n;
  pose->X_WH.translation() += n.col(0);
}

}  // namespace foresight::sim
