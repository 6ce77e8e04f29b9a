// KDE NLL (evaluation.md 7.1): foresight/predictor/metrics.h.
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/metrics.h"
#include "metrics/metrics_internal.h"

namespace foresight {

bool KdeNllOptions::IsValid(std::string* error) const {
  std::string problem;
  if (!(jitter > 0.0)) {
    problem = "KdeNllOptions::jitter = " + std::to_string(jitter) + "; must be > 0";
  } else if (std::isnan(clip)) {
    problem = "KdeNllOptions::clip is NaN; must be a number (+inf disables clipping)";
  }
  if (error != nullptr) *error = problem;
  return problem.empty();
}

namespace internal {

double KdeNllSeries(const double* x0, const double* x1, const double* x2, int n, const double* y,
                    double jitter, double* q) {
  // Sample mean and unbiased covariance, two passes (as numpy's cov) so that identical samples
  // give a covariance of rounding size (~1e-34), far below the jitter.
  double m0 = 0.0, m1 = 0.0, m2 = 0.0;
#pragma omp simd reduction(+ : m0, m1, m2)
  for (int s = 0; s < n; ++s) {
    m0 += x0[s];
    m1 += x1[s];
    m2 += x2[s];
  }
  m0 /= n;
  m1 /= n;
  m2 /= n;
  double c00 = 0.0, c01 = 0.0, c02 = 0.0, c11 = 0.0, c12 = 0.0, c22 = 0.0;
#pragma omp simd reduction(+ : c00, c01, c02, c11, c12, c22)
  for (int s = 0; s < n; ++s) {
    const double d0 = x0[s] - m0, d1 = x1[s] - m1, d2 = x2[s] - m2;
    c00 += d0 * d0;
    c01 += d0 * d1;
    c02 += d0 * d2;
    c11 += d1 * d1;
    c12 += d1 * d2;
    c22 += d2 * d2;
  }
  // Scott's rule for d = 3: H = f² Σ̂ with f = n^(-1/7); then the jitter (HT), which keeps H
  // positive definite when the samples span fewer than three dimensions.
  const double f2 = std::pow(static_cast<double>(n), -2.0 / 7.0);
  const double inv_dof = 1.0 / (n - 1);
  const double h00 = c00 * inv_dof * f2 + jitter;
  const double h01 = c01 * inv_dof * f2;
  const double h02 = c02 * inv_dof * f2;
  const double h11 = c11 * inv_dof * f2 + jitter;
  const double h12 = c12 * inv_dof * f2;
  const double h22 = c22 * inv_dof * f2 + jitter;

  // Cholesky H = L Lᵀ.
  const double l00 = std::sqrt(h00);
  const double l10 = h01 / l00;
  const double l20 = h02 / l00;
  const double l11 = std::sqrt(h11 - l10 * l10);
  const double l21 = (h12 - l20 * l10) / l11;
  const double l22 = std::sqrt(h22 - l20 * l20 - l21 * l21);
  if (!(l00 > 0.0 && l11 > 0.0 && l22 > 0.0)) {
    // Only non-finite samples get here (the jitter makes H positive definite otherwise).
    return std::numeric_limits<double>::quiet_NaN();
  }
  const double r00 = 1.0 / l00, r11 = 1.0 / l11, r22 = 1.0 / l22;
  const double y0 = y[0], y1 = y[1], y2 = y[2];

  // Whitened squared distances q_s = |L⁻¹(y - x_s)|², by forward substitution.
  double q_min = std::numeric_limits<double>::infinity();
#pragma omp simd reduction(min : q_min)
  for (int s = 0; s < n; ++s) {
    const double d0 = y0 - x0[s], d1 = y1 - x1[s], d2 = y2 - x2[s];
    const double z0 = d0 * r00;
    const double z1 = (d1 - l10 * z0) * r11;
    const double z2 = (d2 - l20 * z0 - l21 * z1) * r22;
    const double qs = z0 * z0 + z1 * z1 + z2 * z2;
    q[s] = qs;
    q_min = qs < q_min ? qs : q_min;
  }
  // log Σ_s exp(-q_s/2) = -q_min/2 + log Σ_s exp(-(q_s - q_min)/2).
  double sum = 0.0;
#pragma omp simd reduction(+ : sum)
  for (int s = 0; s < n; ++s) sum += std::exp(-0.5 * (q[s] - q_min));

  const double log_det_2pi_h = 3.0 * std::log(2.0 * std::numbers::pi) +
                               2.0 * (std::log(l00) + std::log(l11) + std::log(l22));
  return 0.5 * q_min - std::log(sum) + 0.5 * log_det_2pi_h + std::log(static_cast<double>(n));
}

}  // namespace internal

double CalcKdeNll(const Eigen::Ref<const Eigen::Matrix3Xd>& x, const Eigen::Vector3d& y,
                  double jitter) {
  const int n = static_cast<int>(x.cols());
  FORESIGHT_THROW_UNLESS(n >= 2, "a KDE needs at least 2 samples, got " + std::to_string(n));
  FORESIGHT_THROW_UNLESS(jitter > 0.0, "jitter must be > 0");
  std::vector<double> soa(4 * static_cast<std::size_t>(n));
  for (int s = 0; s < n; ++s) {
    soa[s] = x(0, s);
    soa[n + s] = x(1, s);
    soa[2 * n + s] = x(2, s);
  }
  return internal::KdeNllSeries(soa.data(), soa.data() + n, soa.data() + 2 * n, n, y.data(), jitter,
                                soa.data() + 3 * n);
}

Eigen::MatrixXd CalcKdeNllPerJoint(const PositionSamples& samples, const PositionTrajectory& truth,
                                   double jitter) {
  internal::CheckSameShape(samples, truth);
  const int n = samples.num_samples();
  FORESIGHT_THROW_UNLESS(n >= 2, "a KDE needs at least 2 samples, got " + std::to_string(n));
  FORESIGHT_THROW_UNLESS(jitter > 0.0, "jitter must be > 0");
  const int num_frames = samples.num_frames(), num_joints = samples.num_joints();
  const std::size_t series = static_cast<std::size_t>(n);
  std::vector<double> soa(series * num_joints * 3);
  std::vector<double> q(series);
  Eigen::MatrixXd nll(num_frames, num_joints);
  for (int t = 0; t < num_frames; ++t) {
    internal::GatherFrame(samples, t, n, soa.data());
    for (int j = 0; j < num_joints; ++j) {
      const double* x = soa.data() + 3 * j * series;
      const double y[3] = {truth(t, j, 0), truth(t, j, 1), truth(t, j, 2)};
      nll(t, j) = internal::KdeNllSeries(x, x + series, x + 2 * series, n, y, jitter, q.data());
    }
  }
  return nll;
}

}  // namespace foresight
