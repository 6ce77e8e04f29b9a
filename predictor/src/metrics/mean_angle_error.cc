// The SO(3) chordal mean and the wrapped Euler mean angle error (evaluation.md 7.4):
// foresight/predictor/metrics.h.
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/metrics.h"
#include "foresight/predictor/rotation.h"
#include "metrics/metrics_internal.h"

namespace foresight {

Eigen::Matrix3d CalcChordalMeanRotation(std::span<const Eigen::Matrix3d> R) {
  FORESIGHT_THROW_UNLESS(!R.empty(), "the mean of no rotations is undefined");
  Eigen::Matrix3d mean = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix3d& Ri : R) mean += Ri;
  mean /= static_cast<double>(R.size());
  // The nearest rotation in the Frobenius norm (roma special_procrustes): flip the smallest
  // singular direction when U Vᵀ is a reflection.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(mean, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  Eigen::Vector3d d(1.0, 1.0, (U * V.transpose()).determinant() < 0.0 ? -1.0 : 1.0);
  return U * d.asDiagonal() * V.transpose();
}

std::vector<Eigen::Matrix3d> CalcChordalMeanRotations(std::span<const Eigen::Matrix3d> R,
                                                      int num_samples) {
  FORESIGHT_THROW_UNLESS(num_samples >= 1,
                         "num_samples = " + std::to_string(num_samples) + "; must be >= 1");
  FORESIGHT_THROW_UNLESS(R.size() % num_samples == 0, std::to_string(R.size()) +
                                                          " rotations are not a multiple of " +
                                                          std::to_string(num_samples) + " samples");
  const std::size_t num_items = R.size() / num_samples;
  std::vector<Eigen::Matrix3d> means(num_items);
  std::vector<Eigen::Matrix3d> item(num_samples);
  for (std::size_t p = 0; p < num_items; ++p) {
    for (int s = 0; s < num_samples; ++s) item[s] = R[s * num_items + p];
    means[p] = CalcChordalMeanRotation(item);
  }
  return means;
}

double WrapAngle(double a) {
  // Floored modulo, as Python's % and torch.remainder: the result takes the divisor's sign.
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  double m = std::fmod(a + std::numbers::pi, kTwoPi);
  if (m < 0.0) m += kTwoPi;
  if (m >= kTwoPi) m = 0.0;  // -tiny + 2π rounds up to 2π
  return m - std::numbers::pi;
}

bool MeanAngleErrorOptions::IsValid(std::string* error) const {
  std::string problem;
  for (const int j : zeroed_joints) {
    if (j < 0) {
      problem = "MeanAngleErrorOptions::zeroed_joints holds " + std::to_string(j) +
                "; joint ids must be >= 0";
      break;
    }
  }
  if (problem.empty() && !(min_truth_std >= 0.0)) {
    problem = "MeanAngleErrorOptions::min_truth_std = " + std::to_string(min_truth_std) +
              "; must be >= 0";
  }
  if (error != nullptr) *error = problem;
  return problem.empty();
}

Eigen::VectorXd CalcEulerAngleErrors(std::span<const Eigen::Matrix3d> R_PJ_truth,
                                     std::span<const Eigen::Matrix3d> R_PJ_predicted,
                                     int num_frames, const MeanAngleErrorOptions& options) {
  std::string problem;
  FORESIGHT_THROW_UNLESS(options.IsValid(&problem), problem);
  FORESIGHT_THROW_UNLESS(num_frames >= 1, "num_frames must be >= 1");
  FORESIGHT_THROW_UNLESS(R_PJ_truth.size() == R_PJ_predicted.size(),
                         "truth has " + std::to_string(R_PJ_truth.size()) +
                             " rotations, the prediction " + std::to_string(R_PJ_predicted.size()));
  FORESIGHT_THROW_UNLESS(R_PJ_truth.size() % num_frames == 0,
                         std::to_string(R_PJ_truth.size()) + " rotations are not a multiple of " +
                             std::to_string(num_frames) + " frames");
  const int num_joints = static_cast<int>(R_PJ_truth.size() / num_frames);
  std::vector<bool> used(num_joints, true);
  for (const int j : options.zeroed_joints) {
    FORESIGHT_THROW_UNLESS(j < num_joints, "zeroed joint " + std::to_string(j) +
                                               " out of range for " + std::to_string(num_joints) +
                                               " joints");
    used[j] = false;
  }
  // d(t, 3j + k) and e_gt(t, 3j + k), frames in rows.
  const int T = num_frames, D = 3 * num_joints;
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(T, D), e_truth = Eigen::MatrixXd::Zero(T, D);
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < num_joints; ++j) {
      if (!used[j]) continue;
      const std::size_t i = static_cast<std::size_t>(t) * num_joints + j;
      const Eigen::Vector3d e_gt = RotationToEulerZyx(R_PJ_truth[i]);
      const Eigen::Vector3d e_pred = RotationToEulerZyx(R_PJ_predicted[i]);
      for (int k = 0; k < 3; ++k) {
        e_truth(t, 3 * j + k) = e_gt[k];
        d(t, 3 * j + k) = options.wrap ? WrapAngle(e_gt[k] - e_pred[k]) : e_gt[k] - e_pred[k];
      }
    }
  }
  if (options.min_truth_std > 0.0) {
    for (int c = 0; c < D; ++c) {
      const double mean = e_truth.col(c).mean();
      const double std = std::sqrt((e_truth.col(c).array() - mean).square().mean());
      if (!(std > options.min_truth_std)) d.col(c).setZero();
    }
  }
  return d.rowwise().norm();
}

Eigen::VectorXd MeanAngleErrorSummary::AtReportFrames(const Eigen::VectorXd& curve) {
  FORESIGHT_THROW_UNLESS(curve.size() >= kMaeReportFrames.back(),
                         "the curve has " + std::to_string(curve.size()) + " frames, need " +
                             std::to_string(kMaeReportFrames.back()));
  Eigen::VectorXd values(kMaeReportFrames.size());
  for (std::size_t i = 0; i < kMaeReportFrames.size(); ++i) {
    values[i] = curve[kMaeReportFrames[i] - 1];
  }
  return values;
}

void MeanAngleErrorAccumulator::Add(int window_index, const std::string& action,
                                    Eigen::VectorXd err) {
  FORESIGHT_THROW_UNLESS(window_index >= 0,
                         "window_index = " + std::to_string(window_index) + "; must be >= 0");
  FORESIGHT_THROW_UNLESS(entries_.empty() || entries_.front().err.size() == err.size(),
                         "window " + std::to_string(window_index) + " has " +
                             std::to_string(err.size()) + " frames, earlier windows " +
                             std::to_string(entries_.front().err.size()));
  entries_.push_back({window_index, action, std::move(err)});
}

void MeanAngleErrorAccumulator::Merge(const MeanAngleErrorAccumulator& other) {
  for (const Entry& e : other.entries_) Add(e.window_index, e.action, e.err);
}

MeanAngleErrorSummary MeanAngleErrorAccumulator::Finalize() const {
  const std::vector<std::size_t> order = internal::WindowOrder(entries_);
  // Sums in window-index order, so that the split over threads cannot change the rounding.
  std::map<std::string, std::pair<Eigen::VectorXd, int>> per_action;
  for (const std::size_t i : order) {
    const Entry& e = entries_[i];
    auto [it, inserted] = per_action.try_emplace(e.action, Eigen::VectorXd::Zero(e.err.size()), 0);
    it->second.first += e.err;
    it->second.second += 1;
  }
  MeanAngleErrorSummary summary;
  summary.table_mean = Eigen::VectorXd::Zero(entries_.front().err.size());
  for (const auto& [action, sum_count] : per_action) {
    summary.actions.push_back(action);
    summary.num_windows.push_back(sum_count.second);
    summary.action_mean.push_back(sum_count.first / sum_count.second);
    summary.table_mean += summary.action_mean.back();
  }
  summary.table_mean /= static_cast<double>(per_action.size());
  return summary;
}

}  // namespace foresight
