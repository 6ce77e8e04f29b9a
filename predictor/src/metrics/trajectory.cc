// Best-of-K ADE, FDE and APD, and HT's x2 upsampling (evaluation.md 7.5):
// foresight/predictor/metrics.h.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "foresight/predictor/error.h"
#include "foresight/predictor/metrics.h"
#include "metrics/metrics_internal.h"

namespace foresight {

namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Writes the upsampled (2T x D) version of the row-major trajectory x (T x D) into out.
void UpsampleInto(const double* x, int num_frames, int width, double* out) {
  const int num_out = 2 * num_frames;
  // torch.nn.functional.interpolate(mode="linear", align_corners=True): source position
  // k (T-1)/(2T-1), weights (1 - λ, λ) on the two neighbours, the last frame kept at the end.
  const double scale = num_frames > 1 ? static_cast<double>(num_frames - 1) / (num_out - 1) : 0.0;
  for (int k = 0; k < num_out; ++k) {
    const double position = scale * k;
    const int i0 = std::min(static_cast<int>(position), num_frames - 1);
    const int i1 = i0 < num_frames - 1 ? i0 + 1 : i0;
    const double lambda1 = position - i0;
    const double lambda0 = 1.0 - lambda1;
    const double* a = x + static_cast<std::size_t>(i0) * width;
    const double* b = x + static_cast<std::size_t>(i1) * width;
    double* o = out + static_cast<std::size_t>(k) * width;
    for (int d = 0; d < width; ++d) o[d] = lambda0 * a[d] + lambda1 * b[d];
  }
}

/// ADE and APD over the rows of flat (K x frames*width, each row one row-major trajectory)
/// against truth (frames*width values).
void AdeAndApd(const RowMatrix& flat, const double* truth, int num_frames, int width, double* ade,
               double* apd) {
  const int num_samples = static_cast<int>(flat.rows());
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < num_samples; ++k) {
    double sum = 0.0;
    for (int t = 0; t < num_frames; ++t) {
      const auto xt = flat.row(k).segment(static_cast<Eigen::Index>(t) * width, width);
      const Eigen::Map<const Eigen::RowVectorXd> yt(truth + static_cast<std::size_t>(t) * width,
                                                    width);
      sum += (xt - yt).norm();
    }
    best = std::min(best, sum / num_frames);
  }
  *ade = best;
  // Mean pairwise distance over k < l (scipy pdist), directly on the differences: a Gram-matrix
  // form would cancel badly for nearly identical samples.
  double total = 0.0;
  for (int k = 0; k < num_samples; ++k) {
    for (int l = k + 1; l < num_samples; ++l) total += (flat.row(k) - flat.row(l)).norm();
  }
  const double num_pairs = 0.5 * num_samples * (num_samples - 1);
  *apd = num_pairs > 0 ? total / num_pairs : 0.0;
}

}  // namespace

bool TrajectoryMetricsOptions::IsValid(std::string* error) const {
  std::string problem;
  if (num_samples < 1) {
    problem =
        "TrajectoryMetricsOptions::num_samples = " + std::to_string(num_samples) + "; must be >= 1";
  }
  if (error != nullptr) *error = problem;
  return problem.empty();
}

Eigen::MatrixXd UpsampleTrajectory(const Eigen::Ref<const Eigen::MatrixXd>& x) {
  FORESIGHT_THROW_UNLESS(x.rows() > 0, "cannot upsample an empty trajectory");
  const int num_frames = static_cast<int>(x.rows()), width = static_cast<int>(x.cols());
  const RowMatrix rows = x;
  RowMatrix out(2 * num_frames, width);
  UpsampleInto(rows.data(), num_frames, width, out.data());
  return out;
}

TrajectoryMetrics CalcTrajectoryMetrics(const PositionSamples& samples,
                                        const PositionTrajectory& truth, int horizon_frames,
                                        const TrajectoryMetricsOptions& options) {
  std::string problem;
  FORESIGHT_THROW_UNLESS(options.IsValid(&problem), problem);
  internal::CheckSameShape(samples, truth);
  FORESIGHT_THROW_UNLESS(horizon_frames >= 1 && horizon_frames <= samples.num_frames(),
                         "horizon_frames = " + std::to_string(horizon_frames) + " not in [1, " +
                             std::to_string(samples.num_frames()) + "]");
  const int num_samples = options.num_samples;
  FORESIGHT_THROW_UNLESS(samples.num_samples() >= num_samples,
                         "need " + std::to_string(num_samples) + " samples, got " +
                             std::to_string(samples.num_samples()));
  const int width = samples.num_joints() * 3;
  const int h = horizon_frames;
  const std::size_t block = static_cast<std::size_t>(h) * width;

  TrajectoryMetrics metrics;
  // FDE: the raw last frame of the horizon, never upsampled.
  double best_fde = std::numeric_limits<double>::infinity();
  const Eigen::Map<const Eigen::RowVectorXd> y_last(truth.data() + (h - 1) * width, width);
  for (int k = 0; k < num_samples; ++k) {
    const Eigen::Map<const Eigen::RowVectorXd> x_last(samples.sample(k) + (h - 1) * width, width);
    best_fde = std::min(best_fde, (x_last - y_last).norm());
  }
  metrics.fde = best_fde;

  if (options.upsample) {
    RowMatrix flat(num_samples, 2 * block);
    for (int k = 0; k < num_samples; ++k) {
      UpsampleInto(samples.sample(k), h, width, flat.row(k).data());
    }
    std::vector<double> truth_up(2 * block);
    UpsampleInto(truth.data(), h, width, truth_up.data());
    AdeAndApd(flat, truth_up.data(), 2 * h, width, &metrics.ade, &metrics.apd);
  } else {
    RowMatrix flat(num_samples, block);
    for (int k = 0; k < num_samples; ++k) {
      std::copy_n(samples.sample(k), block, flat.row(k).data());
    }
    AdeAndApd(flat, truth.data(), h, width, &metrics.ade, &metrics.apd);
  }
  return metrics;
}

}  // namespace foresight
