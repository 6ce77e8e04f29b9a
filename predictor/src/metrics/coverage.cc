// Quantiles and central-interval coverage (evaluation.md 7.3): foresight/predictor/metrics.h.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/metrics.h"
#include "metrics/metrics_internal.h"

namespace foresight {

namespace internal {

QuantilePosition CalcQuantilePosition(int n, double q) {
  QuantilePosition p;
  const double h = (n - 1) * q;  // numpy "linear": virtual index (n - 1) q
  if (h >= n - 1) {
    p.lower = p.upper = n - 1;  // numpy clamps both neighbours to the last value
    return p;
  }
  const double floor_h = std::floor(h);
  p.lower = static_cast<int>(floor_h);
  p.upper = p.lower + 1;
  p.gamma = h - floor_h;
  return p;
}

double QuantileBySelection(const double* x, int n, const QuantilePosition& p,
                           std::vector<double>* scratch) {
  scratch->assign(x, x + n);
  auto lower = scratch->begin() + p.lower;
  std::nth_element(scratch->begin(), lower, scratch->end());
  const double a = *lower;
  // After nth_element every value right of `lower` is >= a, so x_(lower+1) is their minimum.
  const double b = p.upper == p.lower ? a : *std::min_element(lower + 1, scratch->end());
  return NumpyLerp(a, b, p.gamma);
}

RankCounts CountRanks(const double* x, int n, double y) {
  int below = 0, at_or_below = 0;
#pragma omp simd reduction(+ : below, at_or_below)
  for (int s = 0; s < n; ++s) {
    below += x[s] < y ? 1 : 0;
    at_or_below += x[s] <= y ? 1 : 0;
  }
  return {below, at_or_below};
}

bool IsCovered(const double* x, int n, double y, const RankCounts& counts,
               const QuantilePosition& lo, const QuantilePosition& hi,
               std::vector<double>* scratch) {
  // A type-7 quantile lies between its two order statistics a = x_(lower) <= b = x_(upper), and
  // so does its floating-point value in numpy's two-sided lerp form. Hence y >= Q when b <= y
  // (at least upper+1 values <= y) and y < Q when a > y (at most lower values <= y); only
  // a <= y < b needs Q itself. Likewise for y <= Q_hi with the values below y.
  bool above_lower;
  if (counts.at_or_below >= lo.upper + 1) {
    above_lower = true;
  } else if (counts.at_or_below <= lo.lower) {
    above_lower = false;
  } else {
    above_lower = y >= QuantileBySelection(x, n, lo, scratch);
  }
  if (!above_lower) return false;
  if (counts.below <= hi.lower) return true;
  if (counts.below >= hi.upper + 1) return false;
  return y <= QuantileBySelection(x, n, hi, scratch);
}

}  // namespace internal

double CalcQuantile(std::span<const double> x, double q) {
  FORESIGHT_THROW_UNLESS(!x.empty(), "a quantile needs at least one value");
  FORESIGHT_THROW_UNLESS(q >= 0.0 && q <= 1.0, "q = " + std::to_string(q) + " not in [0, 1]");
  const int n = static_cast<int>(x.size());
  std::vector<double> scratch;
  return internal::QuantileBySelection(x.data(), n, internal::CalcQuantilePosition(n, q), &scratch);
}

Eigen::MatrixXd CalcSampleQuantiles(const PositionSamples& samples, double q) {
  const int n = samples.num_samples();
  FORESIGHT_THROW_UNLESS(n > 0, "a quantile needs at least one sample");
  FORESIGHT_THROW_UNLESS(q >= 0.0 && q <= 1.0, "q = " + std::to_string(q) + " not in [0, 1]");
  const int num_frames = samples.num_frames(), width = samples.num_joints() * 3;
  const internal::QuantilePosition position = internal::CalcQuantilePosition(n, q);
  std::vector<double> soa(static_cast<std::size_t>(n) * width), scratch;
  Eigen::MatrixXd quantiles(num_frames, width);
  for (int t = 0; t < num_frames; ++t) {
    internal::GatherFrame(samples, t, n, soa.data());
    for (int k = 0; k < width; ++k) {
      quantiles(t, k) = internal::QuantileBySelection(soa.data() + static_cast<std::size_t>(k) * n,
                                                      n, position, &scratch);
    }
  }
  return quantiles;
}

Eigen::MatrixXi CalcCoverageIndicators(const PositionSamples& samples,
                                       const PositionTrajectory& truth, double level) {
  internal::CheckSameShape(samples, truth);
  const int n = samples.num_samples();
  FORESIGHT_THROW_UNLESS(n > 0, "coverage needs at least one sample");
  FORESIGHT_THROW_UNLESS(level > 0.0 && level < 1.0,
                         "level = " + std::to_string(level) + " not in (0, 1)");
  const int num_frames = samples.num_frames(), width = samples.num_joints() * 3;
  const internal::QuantilePosition lo =
      internal::CalcQuantilePosition(n, internal::LowerProbability(level));
  const internal::QuantilePosition hi =
      internal::CalcQuantilePosition(n, internal::UpperProbability(level));
  std::vector<double> soa(static_cast<std::size_t>(n) * width), scratch;
  Eigen::MatrixXi covered(num_frames, width);
  for (int t = 0; t < num_frames; ++t) {
    internal::GatherFrame(samples, t, n, soa.data());
    for (int k = 0; k < width; ++k) {
      const double* x = soa.data() + static_cast<std::size_t>(k) * n;
      const double y = truth.data()[t * width + k];
      covered(t, k) =
          internal::IsCovered(x, n, y, internal::CountRanks(x, n, y), lo, hi, &scratch) ? 1 : 0;
    }
  }
  return covered;
}

}  // namespace foresight
