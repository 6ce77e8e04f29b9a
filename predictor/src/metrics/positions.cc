// PositionSamples and PositionTrajectory (foresight/predictor/metrics.h).
#include <string>
#include <utility>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/metrics.h"
#include "metrics/metrics_internal.h"

namespace foresight {

namespace {
std::size_t CheckedSize(int num_samples, int num_frames, int num_joints) {
  FORESIGHT_THROW_UNLESS(num_samples >= 0 && num_frames >= 0 && num_joints >= 0,
                         "sizes must be >= 0, got N = " + std::to_string(num_samples) + ", T = " +
                             std::to_string(num_frames) + ", J = " + std::to_string(num_joints));
  return static_cast<std::size_t>(num_samples) * num_frames * num_joints * 3;
}
}  // namespace

PositionSamples::PositionSamples(int num_samples, int num_frames, int num_joints)
    : num_samples_(num_samples),
      num_frames_(num_frames),
      num_joints_(num_joints),
      data_(CheckedSize(num_samples, num_frames, num_joints), 0.0) {}

PositionSamples::PositionSamples(int num_samples, int num_frames, int num_joints,
                                 std::vector<double> values)
    : num_samples_(num_samples),
      num_frames_(num_frames),
      num_joints_(num_joints),
      data_(std::move(values)) {
  const std::size_t expected = CheckedSize(num_samples, num_frames, num_joints);
  FORESIGHT_THROW_UNLESS(data_.size() == expected,
                         "expected N*T*J*3 = " + std::to_string(expected) + " values, got " +
                             std::to_string(data_.size()));
}

PositionTrajectory::PositionTrajectory(int num_frames, int num_joints)
    : num_frames_(num_frames),
      num_joints_(num_joints),
      data_(CheckedSize(1, num_frames, num_joints), 0.0) {}

PositionTrajectory::PositionTrajectory(int num_frames, int num_joints, std::vector<double> values)
    : num_frames_(num_frames), num_joints_(num_joints), data_(std::move(values)) {
  const std::size_t expected = CheckedSize(1, num_frames, num_joints);
  FORESIGHT_THROW_UNLESS(data_.size() == expected, "expected T*J*3 = " + std::to_string(expected) +
                                                       " values, got " +
                                                       std::to_string(data_.size()));
}

namespace internal {

void CheckSameShape(const PositionSamples& samples, const PositionTrajectory& truth) {
  FORESIGHT_THROW_UNLESS(
      samples.num_frames() == truth.num_frames() && samples.num_joints() == truth.num_joints(),
      "samples have T = " + std::to_string(samples.num_frames()) +
          ", J = " + std::to_string(samples.num_joints()) + " but truth has T = " +
          std::to_string(truth.num_frames()) + ", J = " + std::to_string(truth.num_joints()));
}

void GatherFrame(const PositionSamples& samples, int t, int num_samples, double* soa) {
  const int width = samples.num_joints() * 3;
  const std::size_t n = static_cast<std::size_t>(num_samples);
  for (int s = 0; s < num_samples; ++s) {
    const double* frame = samples.sample(s) + static_cast<std::size_t>(t) * width;
    for (int k = 0; k < width; ++k) soa[k * n + s] = frame[k];
  }
}

}  // namespace internal
}  // namespace foresight
