// PositionSamples and PositionTrajectory (foresight/predictor/metrics.h).
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/metrics.h"
#include "foresight/predictor/skeleton.h"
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

namespace {
void CopyFrame(const Eigen::Matrix3Xd& p_HJ, std::span<const int> joints, double* out) {
  for (std::size_t p = 0; p < joints.size(); ++p) {
    const int j = joints[p];
    FORESIGHT_THROW_UNLESS(j >= 0 && j < p_HJ.cols(), "joint " + std::to_string(j) +
                                                          " not in a frame of " +
                                                          std::to_string(p_HJ.cols()) + " joints");
    for (int c = 0; c < 3; ++c) out[3 * p + c] = p_HJ(c, j);
  }
}
}  // namespace

PositionSamples MakePositionSamples(const std::vector<std::vector<Eigen::Matrix3Xd>>& p_HJ,
                                    std::span<const int> joints) {
  if (joints.empty()) joints = KeptJoints();
  const int num_samples = static_cast<int>(p_HJ.size());
  const int num_frames = num_samples > 0 ? static_cast<int>(p_HJ.front().size()) : 0;
  const int num_joints = static_cast<int>(joints.size());
  PositionSamples samples(num_samples, num_frames, num_joints);
  for (int s = 0; s < num_samples; ++s) {
    FORESIGHT_THROW_UNLESS(static_cast<int>(p_HJ[s].size()) == num_frames,
                           "sample " + std::to_string(s) + " has " +
                               std::to_string(p_HJ[s].size()) + " frames, sample 0 has " +
                               std::to_string(num_frames));
    for (int t = 0; t < num_frames; ++t) {
      CopyFrame(p_HJ[s][t], joints, &samples(s, t, 0, 0));
    }
  }
  return samples;
}

PositionTrajectory MakePositionTrajectory(const std::vector<Eigen::Matrix3Xd>& p_HJ,
                                          std::span<const int> joints) {
  if (joints.empty()) joints = KeptJoints();
  const int num_frames = static_cast<int>(p_HJ.size());
  PositionTrajectory trajectory(num_frames, static_cast<int>(joints.size()));
  for (int t = 0; t < num_frames; ++t) CopyFrame(p_HJ[t], joints, &trajectory(t, 0, 0));
  return trajectory;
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
  // Consecutive samples' frames are T*J*3 values apart (19 KB for the P1 window), a stride the
  // hardware prefetcher does not follow: without this the loop waits on a miss per sample.
  constexpr int kPrefetchDistance = 8;  // samples ahead
  const std::size_t frame_bytes = static_cast<std::size_t>(width) * sizeof(double);
  for (int s = 0; s < num_samples; ++s) {
    if (s + kPrefetchDistance < num_samples) {
      const char* ahead = reinterpret_cast<const char*>(samples.sample(s + kPrefetchDistance) +
                                                        static_cast<std::size_t>(t) * width);
      for (std::size_t b = 0; b < frame_bytes; b += 64) __builtin_prefetch(ahead + b);
      __builtin_prefetch(ahead + frame_bytes - 1);
    }
    const double* frame = samples.sample(s) + static_cast<std::size_t>(t) * width;
    for (int k = 0; k < width; ++k) soa[k * n + s] = frame[k];
  }
}

}  // namespace internal
}  // namespace foresight
