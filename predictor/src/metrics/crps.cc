// CRPS (evaluation.md 7.2): foresight/predictor/metrics.h.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/metrics.h"
#include "metrics/metrics_internal.h"

namespace foresight {

namespace internal {

double CrpsSorted(const double* sorted, int m, double y) {
  // (1/M) Σ|x_i - y| - (1/(2M²)) Σ_i Σ_k |x_i - x_k|, with the double sum written as
  // 2 Σ_i (2i - M - 1) x_(i) (i = 1..M) for ascending x: O(M) after the sort.
  double abs_error = 0.0;
  double spread = 0.0;
  for (int i = 0; i < m; ++i) {
    abs_error += std::abs(sorted[i] - y);
    spread += static_cast<double>(2 * i + 1 - m) * sorted[i];
  }
  const double md = static_cast<double>(m);
  return abs_error / md - spread / (md * md);
}

}  // namespace internal

double CalcCrpsEnsemble(std::span<const double> x, double y) {
  FORESIGHT_THROW_UNLESS(!x.empty(), "CRPS needs at least one sample");
  std::vector<double> sorted(x.begin(), x.end());
  std::sort(sorted.begin(), sorted.end());
  return internal::CrpsSorted(sorted.data(), static_cast<int>(sorted.size()), y);
}

Eigen::MatrixXd CalcCrpsPerCoordinate(const PositionSamples& samples,
                                      const PositionTrajectory& truth, int num_samples) {
  internal::CheckSameShape(samples, truth);
  FORESIGHT_THROW_UNLESS(samples.num_samples() > 0, "CRPS needs at least one sample");
  FORESIGHT_THROW_UNLESS(num_samples >= 0 && num_samples <= samples.num_samples(),
                         "num_samples = " + std::to_string(num_samples) + " not in [0, " +
                             std::to_string(samples.num_samples()) + "]");
  const int m = num_samples == 0 ? samples.num_samples() : num_samples;
  const int num_frames = samples.num_frames(), width = samples.num_joints() * 3;
  std::vector<double> soa(static_cast<std::size_t>(m) * width);
  Eigen::MatrixXd crps(num_frames, width);
  for (int t = 0; t < num_frames; ++t) {
    internal::GatherFrame(samples, t, m, soa.data());
    for (int k = 0; k < width; ++k) {
      double* series = soa.data() + static_cast<std::size_t>(k) * m;
      std::sort(series, series + m);
      crps(t, k) = internal::CrpsSorted(series, m, truth.data()[t * width + k]);
    }
  }
  return crps;
}

}  // namespace foresight
