// All P1 metrics of a window, the parallel batch, and the accumulator (evaluation.md 7.1-7.3,
// 7.5): foresight/predictor/metrics.h.
#include <algorithm>
#include <cmath>
#include <exception>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/metrics.h"
#include "metrics/metrics_internal.h"

namespace foresight {

bool ProbabilisticMetricsOptions::IsValid(std::string* error) const {
  std::string problem;
  // The nested options name their own fields.
  if (kde.IsValid(&problem) && trajectory.IsValid(&problem)) {
    if (crps_num_samples < 1) {
      problem =
          "ProbabilisticMetricsOptions::crps_num_samples = " + std::to_string(crps_num_samples) +
          "; must be >= 1";
    }
    for (const double level : coverage_levels) {
      if (problem.empty() && !(level > 0.0 && level < 1.0)) {
        problem = "ProbabilisticMetricsOptions::coverage_levels holds " + std::to_string(level) +
                  "; each level must be in (0, 1)";
      }
    }
    for (const int h : horizons_frames) {
      if (problem.empty() && h < 1) {
        problem = "ProbabilisticMetricsOptions::horizons_frames holds " + std::to_string(h) +
                  "; each horizon must be >= 1";
      }
    }
  }
  if (error != nullptr) *error = problem;
  return problem.empty();
}

namespace {

void CheckWindow(const PositionSamples& samples, const PositionTrajectory& truth,
                 const ProbabilisticMetricsOptions& options) {
  std::string problem;
  FORESIGHT_THROW_UNLESS(options.IsValid(&problem), problem);
  internal::CheckSameShape(samples, truth);
  const int n = samples.num_samples();
  FORESIGHT_THROW_UNLESS(
      samples.num_joints() > *std::max_element(kHipPositions.begin(), kHipPositions.end()),
      "J = " + std::to_string(samples.num_joints()) +
          "; the kept-joint positions must include the hips (0 and 3)");
  FORESIGHT_THROW_UNLESS(n >= 1, "no samples");
  if (options.compute_kde_nll) {
    FORESIGHT_THROW_UNLESS(n >= 2, "a KDE needs at least 2 samples, got " + std::to_string(n));
  }
  if (options.compute_crps) {
    FORESIGHT_THROW_UNLESS(n >= options.crps_num_samples,
                           "CRPS uses " + std::to_string(options.crps_num_samples) +
                               " samples, got " + std::to_string(n));
  }
  if (options.compute_trajectory) {
    FORESIGHT_THROW_UNLESS(n >= options.trajectory.num_samples,
                           "ADE/FDE/APD use " + std::to_string(options.trajectory.num_samples) +
                               " samples, got " + std::to_string(n));
    for (const int h : options.horizons_frames) {
      FORESIGHT_THROW_UNLESS(h <= samples.num_frames(),
                             "horizon " + std::to_string(h) +
                                 " frames exceeds T = " + std::to_string(samples.num_frames()));
    }
  }
}

bool IsHip(int j) {
  return std::find(kHipPositions.begin(), kHipPositions.end(), j) != kHipPositions.end();
}

ProbabilisticWindowMetrics CalcChecked(const PositionSamples& samples,
                                       const PositionTrajectory& truth,
                                       const ProbabilisticMetricsOptions& options) {
  const int n = samples.num_samples();
  const int num_frames = samples.num_frames(), num_joints = samples.num_joints();
  const int width = num_joints * 3;
  const int num_levels = static_cast<int>(options.coverage_levels.size());
  const int num_kept14 = num_joints - static_cast<int>(kHipPositions.size());
  const std::size_t series = static_cast<std::size_t>(n);

  ProbabilisticWindowMetrics m;
  if (options.compute_kde_nll) {
    m.kde_nll_sum16 = Eigen::VectorXd::Zero(num_frames);
    m.kde_nll_sum14 = Eigen::VectorXd::Zero(num_frames);
  }
  if (options.compute_crps) {
    m.crps16 = Eigen::VectorXd::Zero(num_frames);
    m.crps14 = Eigen::VectorXd::Zero(num_frames);
    m.crps32 = Eigen::VectorXd::Zero(num_frames);
  }
  if (options.compute_coverage) {
    m.coverage16 = Eigen::MatrixXd::Zero(num_frames, num_levels);
    m.coverage14 = Eigen::MatrixXd::Zero(num_frames, num_levels);
  }
  std::vector<internal::QuantilePosition> lo(num_levels), hi(num_levels);
  for (int l = 0; l < num_levels; ++l) {
    lo[l] =
        internal::CalcQuantilePosition(n, internal::LowerProbability(options.coverage_levels[l]));
    hi[l] =
        internal::CalcQuantilePosition(n, internal::UpperProbability(options.coverage_levels[l]));
  }

  if (options.compute_kde_nll || options.compute_crps || options.compute_coverage) {
    std::vector<double> soa(series * width), q(series), scratch;
    std::vector<double> first(options.compute_crps ? options.crps_num_samples : 0);
    const int m_crps = static_cast<int>(first.size());
    for (int t = 0; t < num_frames; ++t) {
      // One transposition of frame t serves every per-(j, c) series below.
      internal::GatherFrame(samples, t, n, soa.data());
      const double* y = truth.data() + static_cast<std::size_t>(t) * width;
      if (options.compute_kde_nll) {
        for (int j = 0; j < num_joints; ++j) {
          const double* x = soa.data() + 3 * j * series;
          const double nll = internal::KdeNllSeries(x, x + series, x + 2 * series, n, y + 3 * j,
                                                    options.kde.jitter, q.data());
          if (nll > options.kde.clip) ++m.num_kde_nll_clipped;
          const double clipped = std::min(nll, options.kde.clip);  // NaN stays NaN
          m.kde_nll_sum16[t] += clipped;
          if (!IsHip(j)) m.kde_nll_sum14[t] += clipped;
        }
      }
      for (int k = 0; k < width; ++k) {
        const double* x = soa.data() + k * series;
        const bool hip = IsHip(k / 3);
        if (options.compute_crps) {
          std::copy_n(x, m_crps, first.begin());
          std::sort(first.begin(), first.end());
          const double crps = internal::CrpsSorted(first.data(), m_crps, y[k]);
          m.crps16[t] += crps;
          if (!hip) m.crps14[t] += crps;
        }
        if (options.compute_coverage) {
          const internal::RankCounts counts = internal::CountRanks(x, n, y[k]);
          for (int l = 0; l < num_levels; ++l) {
            if (internal::IsCovered(x, n, y[k], counts, lo[l], hi[l], &scratch)) {
              m.coverage16(t, l) += 1.0;
              if (!hip) m.coverage14(t, l) += 1.0;
            }
          }
        }
      }
    }
    if (options.compute_crps) {
      m.crps32 = m.crps16 / (3.0 * kNumSkeletonJoints);  // ignored joints count as 0
      m.crps16 /= 3.0 * num_joints;
      m.crps14 /= 3.0 * num_kept14;
    }
    if (options.compute_coverage) {
      m.coverage16 /= 3.0 * num_joints;
      m.coverage14 /= 3.0 * num_kept14;
    }
  }

  if (options.compute_trajectory) {
    TrajectoryMetricsOptions raw = options.trajectory, up = options.trajectory;
    raw.upsample = false;
    up.upsample = true;
    for (const int h : options.horizons_frames) {
      m.trajectory.push_back(CalcTrajectoryMetrics(samples, truth, h, raw));
      m.trajectory_upsampled.push_back(CalcTrajectoryMetrics(samples, truth, h, up));
    }
  }
  return m;
}

/// Zero-valued metrics with the shapes of w.
ProbabilisticWindowMetrics ZeroLike(const ProbabilisticWindowMetrics& w) {
  ProbabilisticWindowMetrics z;
  z.kde_nll_sum16 = Eigen::VectorXd::Zero(w.kde_nll_sum16.size());
  z.kde_nll_sum14 = Eigen::VectorXd::Zero(w.kde_nll_sum14.size());
  z.crps16 = Eigen::VectorXd::Zero(w.crps16.size());
  z.crps14 = Eigen::VectorXd::Zero(w.crps14.size());
  z.crps32 = Eigen::VectorXd::Zero(w.crps32.size());
  z.coverage16 = Eigen::MatrixXd::Zero(w.coverage16.rows(), w.coverage16.cols());
  z.coverage14 = Eigen::MatrixXd::Zero(w.coverage14.rows(), w.coverage14.cols());
  z.trajectory.resize(w.trajectory.size());
  z.trajectory_upsampled.resize(w.trajectory_upsampled.size());
  return z;
}

bool SameShape(const ProbabilisticWindowMetrics& a, const ProbabilisticWindowMetrics& b) {
  return a.kde_nll_sum16.size() == b.kde_nll_sum16.size() &&
         a.kde_nll_sum14.size() == b.kde_nll_sum14.size() && a.crps16.size() == b.crps16.size() &&
         a.crps14.size() == b.crps14.size() && a.crps32.size() == b.crps32.size() &&
         a.coverage16.rows() == b.coverage16.rows() && a.coverage16.cols() == b.coverage16.cols() &&
         a.coverage14.rows() == b.coverage14.rows() && a.coverage14.cols() == b.coverage14.cols() &&
         a.trajectory.size() == b.trajectory.size() &&
         a.trajectory_upsampled.size() == b.trajectory_upsampled.size();
}

void AddInto(const ProbabilisticWindowMetrics& w, ProbabilisticWindowMetrics* sum) {
  sum->kde_nll_sum16 += w.kde_nll_sum16;
  sum->kde_nll_sum14 += w.kde_nll_sum14;
  sum->num_kde_nll_clipped += w.num_kde_nll_clipped;
  sum->crps16 += w.crps16;
  sum->crps14 += w.crps14;
  sum->crps32 += w.crps32;
  sum->coverage16 += w.coverage16;
  sum->coverage14 += w.coverage14;
  auto add = [](const std::vector<TrajectoryMetrics>& from, std::vector<TrajectoryMetrics>* to) {
    for (std::size_t h = 0; h < from.size(); ++h) {
      (*to)[h].ade += from[h].ade;
      (*to)[h].fde += from[h].fde;
      (*to)[h].apd += from[h].apd;
    }
  };
  add(w.trajectory, &sum->trajectory);
  add(w.trajectory_upsampled, &sum->trajectory_upsampled);
}

/// Divides every mean-type field by n (the clipped count stays a total).
void DivideBy(int n, ProbabilisticWindowMetrics* sum) {
  const double d = static_cast<double>(n);
  sum->kde_nll_sum16 /= d;
  sum->kde_nll_sum14 /= d;
  sum->crps16 /= d;
  sum->crps14 /= d;
  sum->crps32 /= d;
  sum->coverage16 /= d;
  sum->coverage14 /= d;
  for (auto* list : {&sum->trajectory, &sum->trajectory_upsampled}) {
    for (TrajectoryMetrics& t : *list) {
      t.ade /= d;
      t.fde /= d;
      t.apd /= d;
    }
  }
}

}  // namespace

ProbabilisticWindowMetrics CalcProbabilisticWindowMetrics(
    const PositionSamples& samples, const PositionTrajectory& truth,
    const ProbabilisticMetricsOptions& options) {
  CheckWindow(samples, truth, options);
  return CalcChecked(samples, truth, options);
}

std::vector<ProbabilisticWindowMetrics> CalcProbabilisticWindowMetricsBatch(
    std::span<const PositionSamples> samples, std::span<const PositionTrajectory> truths,
    const ProbabilisticMetricsOptions& options) {
  FORESIGHT_THROW_UNLESS(samples.size() == truths.size(),
                         std::to_string(samples.size()) + " sample sets but " +
                             std::to_string(truths.size()) + " truths");
  // Every check throws here, before the parallel region (exceptions must not leave it).
  for (std::size_t w = 0; w < samples.size(); ++w) CheckWindow(samples[w], truths[w], options);
  const int num_windows = static_cast<int>(samples.size());
  std::vector<ProbabilisticWindowMetrics> results(num_windows);
  std::exception_ptr failure;
#pragma omp parallel for schedule(dynamic)
  for (int w = 0; w < num_windows; ++w) {
    try {
      results[w] = CalcChecked(samples[w], truths[w], options);
    } catch (...) {
#pragma omp critical(foresight_metrics_batch_failure)
      if (!failure) failure = std::current_exception();
    }
  }
  if (failure) std::rethrow_exception(failure);
  return results;
}

ProbabilisticMetricsAccumulator::ProbabilisticMetricsAccumulator(
    ProbabilisticMetricsOptions options)
    : options_(std::move(options)) {
  std::string problem;
  FORESIGHT_THROW_UNLESS(options_.IsValid(&problem), problem);
}

void ProbabilisticMetricsAccumulator::AddWindow(int window_index, const std::string& group,
                                                const PositionSamples& samples,
                                                const PositionTrajectory& truth) {
  Add(window_index, group, CalcProbabilisticWindowMetrics(samples, truth, options_));
}

void ProbabilisticMetricsAccumulator::Add(int window_index, const std::string& group,
                                          ProbabilisticWindowMetrics metrics) {
  FORESIGHT_THROW_UNLESS(window_index >= 0,
                         "window_index = " + std::to_string(window_index) + "; must be >= 0");
  FORESIGHT_THROW_UNLESS(entries_.empty() || SameShape(entries_.front().metrics, metrics),
                         "window " + std::to_string(window_index) +
                             " has other metric parts or frame counts than the windows before");
  entries_.push_back({window_index, group, std::move(metrics)});
}

void ProbabilisticMetricsAccumulator::Merge(const ProbabilisticMetricsAccumulator& other) {
  for (const Entry& e : other.entries_) Add(e.window_index, e.group, e.metrics);
}

ProbabilisticMetricsSummary ProbabilisticMetricsAccumulator::Finalize() const {
  const std::vector<std::size_t> order = internal::WindowOrder(entries_);
  // A plain mean over all windows (evaluation.md 7.1 item 5), summed in window-index order.
  ProbabilisticMetricsSummary summary;
  summary.all.mean = ZeroLike(entries_.front().metrics);
  for (const std::size_t i : order) {
    const Entry& e = entries_[i];
    AddInto(e.metrics, &summary.all.mean);
    ++summary.all.num_windows;
    auto [it, inserted] = summary.group.try_emplace(e.group);
    if (inserted) it->second.mean = ZeroLike(e.metrics);
    AddInto(e.metrics, &it->second.mean);
    ++it->second.num_windows;
  }
  DivideBy(summary.all.num_windows, &summary.all.mean);
  for (auto& [name, means] : summary.group) DivideBy(means.num_windows, &means.mean);
  return summary;
}

}  // namespace foresight
