// Implementation of CalcKMeans (foresight/predictor/train.h): k-means++ seeding, then Lloyd.
#include <limits>
#include <random>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/train.h"

namespace foresight {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

MatrixXd CalcKMeans(const Eigen::Ref<const MatrixXd>& points, int k, int max_iterations,
                    std::uint64_t seed) {
  const Index H = points.rows(), n = points.cols();
  FORESIGHT_THROW_UNLESS(k > 0 && n > 0, "k = " + std::to_string(k) + ", n = " + std::to_string(n));
  std::mt19937_64 rng(seed);
  MatrixXd centres(H, k);
  // k-means++: first centre uniform, then each with probability ∝ squared distance.
  VectorXd best_d2(n);
  centres.col(0) = points.col(std::uniform_int_distribution<Index>(0, n - 1)(rng));
  best_d2 = (points.colwise() - centres.col(0)).colwise().squaredNorm().transpose();
  for (int c = 1; c < k; ++c) {
    const double total = best_d2.sum();
    Index pick = 0;
    if (total > 0) {
      double u = std::uniform_real_distribution<double>(0.0, total)(rng);
      for (pick = 0; pick < n - 1; ++pick) {
        u -= best_d2(pick);
        if (u <= 0) break;
      }
    } else {
      pick = std::uniform_int_distribution<Index>(0, n - 1)(rng);
    }
    centres.col(c) = points.col(pick);
    best_d2 =
        best_d2.cwiseMin((points.colwise() - centres.col(c)).colwise().squaredNorm().transpose());
  }
  // Lloyd until the assignments are stable.
  std::vector<int> assign(n, -1);
  const VectorXd p_sqnorm = points.colwise().squaredNorm().transpose();
  MatrixXd d2(k, n), sums(H, k);
  std::vector<Index> counts(k);
  for (int it = 0; it < max_iterations; ++it) {
    const VectorXd c_sqnorm = centres.colwise().squaredNorm().transpose();
    d2.noalias() = -2.0 * centres.transpose() * points;
    d2.colwise() += c_sqnorm;
    d2.rowwise() += p_sqnorm.transpose();
    bool changed = false;
    for (Index j = 0; j < n; ++j) {
      Index c;
      d2.col(j).minCoeff(&c);
      if (assign[j] != c) {
        assign[j] = static_cast<int>(c);
        changed = true;
      }
    }
    if (!changed && it > 0) break;
    sums.setZero();
    std::fill(counts.begin(), counts.end(), 0);
    for (Index j = 0; j < n; ++j) {
      sums.col(assign[j]) += points.col(j);
      ++counts[assign[j]];
    }
    for (int c = 0; c < k; ++c) {
      if (counts[c] > 0) {
        centres.col(c) = sums.col(c) / static_cast<double>(counts[c]);
      } else {
        // Re-seed with the point farthest from its own centre.
        Index far = 0;
        double far_d2 = -1;
        for (Index j = 0; j < n; ++j) {
          const double dj = (points.col(j) - centres.col(assign[j])).squaredNorm();
          if (dj > far_d2) {
            far_d2 = dj;
            far = j;
          }
        }
        centres.col(c) = points.col(far);
        assign[far] = c;
      }
    }
  }
  // Exactly coincident centres make K_uu singular: nudge duplicates.
  std::normal_distribution<double> n01;
  for (int a = 1; a < k; ++a) {
    for (int b = 0; b < a; ++b) {
      if (centres.col(a) == centres.col(b)) {
        for (Index i = 0; i < H; ++i) centres(i, a) += 1e-6 * n01(rng);
        b = -1;  // re-check against every earlier centre
      }
    }
  }
  return centres;
}

}  // namespace foresight
