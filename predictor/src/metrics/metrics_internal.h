// Private helpers shared by the metric sources (predictor/src/metrics/*.cc): the per-series
// kernels that the public per-window functions and CalcProbabilisticWindowMetrics both call, so
// that the fixture-tested primitives and the fast window path are the same code.
#pragma once

#include <algorithm>
#include <numeric>
#include <string>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/metrics.h"

namespace foresight::internal {

/// Copies frame t of samples 0..num_samples-1 into structure-of-arrays form:
/// soa[(j*3 + c)*num_samples + s] = samples(s, t, j, c), so that each (j, c) series is contiguous.
/// Reading sample by sample keeps the strided source access to whole cache lines (J*3 values).
/// soa must hold J*3*num_samples values.
void GatherFrame(const PositionSamples& samples, int t, int num_samples, double* soa);

/// Unclipped KDE NLL at y of the n points (x0[s], x1[s], x2[s]) (n >= 2; see CalcKdeNll).
/// q is scratch for n values.
double KdeNllSeries(const double* x0, const double* x1, const double* x2, int n, const double* y,
                    double jitter, double* q);

/// Standard ensemble CRPS of m ascending values at y.
double CrpsSorted(const double* sorted, int m, double y);

/// numpy's order-statistic positions for probability q over n values (virtual index (n-1) q).
struct QuantilePosition {
  int lower = 0;       ///< ⌊h⌋, or n-1 when h >= n-1
  int upper = 0;       ///< lower + 1, or n-1 when h >= n-1
  double gamma = 0.0;  ///< h - ⌊h⌋
};
QuantilePosition CalcQuantilePosition(int n, double q);

/// numpy's _lerp: a + (b-a) g, or b - (b-a)(1-g) when g >= 0.5.
inline double NumpyLerp(double a, double b, double g) {
  const double diff = b - a;
  return g >= 0.5 ? b - diff * (1.0 - g) : a + diff * g;
}

/// The quantile at position p of the n values x, by selection (x is not modified; scratch is
/// resized to n).
double QuantileBySelection(const double* x, int n, const QuantilePosition& p,
                           std::vector<double>* scratch);

/// Counts of the n values below y and at or below y.
struct RankCounts {
  int below = 0;
  int at_or_below = 0;
};
RankCounts CountRanks(const double* x, int n, double y);

/// 1[Q_lo <= y <= Q_hi] for the n values x with their rank counts at y. Exact: decided from the
/// counts unless y lies between the two order statistics that bracket a bound, and only then
/// computed by selection.
bool IsCovered(const double* x, int n, double y, const RankCounts& counts,
               const QuantilePosition& lo, const QuantilePosition& hi,
               std::vector<double>* scratch);

/// Central-interval quantile probabilities of a level: (1 - level)/2 and (1 + level)/2.
inline double LowerProbability(double level) { return (1.0 - level) / 2.0; }
inline double UpperProbability(double level) { return (1.0 + level) / 2.0; }

/// Throws std::invalid_argument unless samples and truth have the same T and J.
void CheckSameShape(const PositionSamples& samples, const PositionTrajectory& truth);

/// Indices of entries (each with a window_index) sorted by window index, so that accumulators
/// sum in window order whatever the split over threads was. @throws std::invalid_argument if
/// no entry was added or a window was added twice.
template <typename Entry>
std::vector<std::size_t> WindowOrder(const std::vector<Entry>& entries) {
  FORESIGHT_THROW_UNLESS(!entries.empty(), "no window was added");
  std::vector<std::size_t> order(entries.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&entries](std::size_t a, std::size_t b) {
    return entries[a].window_index < entries[b].window_index;
  });
  for (std::size_t i = 1; i < order.size(); ++i) {
    FORESIGHT_THROW_UNLESS(
        entries[order[i]].window_index != entries[order[i - 1]].window_index,
        "window " + std::to_string(entries[order[i]].window_index) + " was added twice");
  }
  return order;
}

}  // namespace foresight::internal
