// Tests predictor/src/gp/train.cc and kmeans.cc: training on series drawn from a known
// Gaussian process (a stable AR(2) process per group), determinism, thread independence, the
// failure path, K-means and the options' checks.
#include "foresight/predictor/train.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/gp.h"

namespace foresight {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr int kH = 6, kF = 5, kT = 3000, kSplit = 2200;

// Each group's series is a stationary AR(2) process, i.e. a Gaussian process in time with a
// damped-oscillator covariance, with its own frequency; normalised to unit variance.
struct Synthetic {
  GpTrainingData data;
  std::vector<std::int64_t> train, val;
};

Synthetic MakeSynthetic(int groups) {
  Synthetic s;
  s.data.input_size = kH;
  s.data.output_size = kF;
  s.data.series.resize(groups, kT);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01;
  for (int g = 0; g < groups; ++g) {
    const double r = 0.95, w = 0.15 + 0.1 * g;
    const double a1 = 2 * r * std::cos(w), a2 = -r * r;
    double x1 = 0, x2 = 0;
    VectorXd x(kT);
    for (int t = -200; t < kT; ++t) {
      const double x0 = a1 * x1 + a2 * x2 + 0.3 * n01(rng);
      x2 = x1;
      x1 = x0;
      if (t >= 0) x(t) = x0;
    }
    x = (x.array() - x.mean()) / std::sqrt((x.array() - x.mean()).square().mean());
    s.data.series.row(g) = x.cast<float>().transpose();
  }
  for (std::int64_t t = 0; t + kH + kF <= kSplit; ++t) s.train.push_back(t);
  for (std::int64_t t = kSplit + 50; t + kH + kF <= kT; t += 3) s.val.push_back(t);
  return s;
}

GpConfig SmallConfig() {
  GpConfig c;
  c.input_size = kH;
  c.output_size = kF;
  c.num_latents = 2;
  c.num_inducing = 10;
  return c;
}

TrainOptions SmallOptions() {
  TrainOptions o;
  o.minibatch_size = 64;  // many small steps: Adam needs a few hundred to move the noise
  o.max_epochs = 12;
  o.warmup_epochs = 1;
  o.kmeans_sample_size = 1000;
  o.seed = 3;
  return o;
}

// Training-split windows only, as GpTrainingData whose window_starts are `windows`.
GpTrainingData Subset(const GpTrainingData& data, const std::vector<std::int64_t>& windows) {
  GpTrainingData d = data;
  d.window_starts = windows;
  return d;
}

// Zero velocity: ŷ_t = x_H (last observed value), with a per-step Gaussian variance fitted on
// the training windows; mean NLL per value on the validation windows.
double ZeroVelocityNll(const Synthetic& s, int groups) {
  double total = 0;
  for (int g = 0; g < groups; ++g) {
    const auto row = s.data.series.row(g).cast<double>();
    VectorXd var = VectorXd::Zero(kF);
    for (std::int64_t w : s.train) {
      for (int t = 0; t < kF; ++t) var(t) += std::pow(row(w + kH + t) - row(w + kH - 1), 2);
    }
    var /= static_cast<double>(s.train.size());
    for (std::int64_t w : s.val) {
      for (int t = 0; t < kF; ++t) {
        const double e = row(w + kH + t) - row(w + kH - 1);
        total += 0.5 * (std::log(2 * M_PI * var(t)) + e * e / var(t));
      }
    }
  }
  return total / (groups * static_cast<double>(s.val.size()) * kF);
}

TEST(Train, BeatsPriorAndZeroVelocityOnKnownGp) {
  const int G = 2;
  const Synthetic s = MakeSynthetic(G);
  const GpTrainingData train = Subset(s.data, s.train);
  const GpTrainingData val = Subset(s.data, s.val);
  GpParameters params(SmallConfig(), G);
  TrainOptions options = SmallOptions();
  InitializeGpParameters(options, train, &params);
  const double prior_nll = CalcMeanNll(params, val);
  std::vector<EpochReport> reports;
  options.progress = [&](const EpochReport& r) {
    reports.push_back(r);
    if (std::getenv("GP_VERBOSE")) std::printf("%s\n", r.BriefReport().c_str());
  };
  options.validation_nll = [&](const GpParameters& p) { return CalcMeanNll(p, val); };
  const TrainSummary summary = Train(options, train, &params);
  ASSERT_NE(summary.status, TrainStatus::kFailed) << summary.message;
  EXPECT_EQ(summary.num_skipped_updates, 0);
  ASSERT_EQ(static_cast<int>(reports.size()), summary.epochs);
  EXPECT_EQ(reports.front().epoch, 1);
  EXPECT_GT(reports.back().elbo_per_datum, reports.front().elbo_per_datum);
  const double nll = CalcMeanNll(params, val);
  EXPECT_EQ(nll, summary.best_val_nll);  // the best epoch's parameters are kept
  const double zv_nll = ZeroVelocityNll(s, G);
  EXPECT_LT(nll, prior_nll - 0.3) << "prior " << prior_nll;
  EXPECT_LT(nll, zv_nll - 0.3) << "zero velocity " << zv_nll;
  EXPECT_FALSE(summary.BriefReport().empty());
}

TEST(Train, DeterministicAndIndependentOfThreadCount) {
  const int G = 3;
  const Synthetic s = MakeSynthetic(G);
  const GpTrainingData train = Subset(s.data, s.train);
  TrainOptions options = SmallOptions();
  options.max_epochs = 2;
  GpParameters init(SmallConfig(), G);
  InitializeGpParameters(options, train, &init);
  std::vector<VectorXd> results;
  for (int threads : {1, 2, 1}) {
    GpParameters params = init;
    options.num_threads = threads;
    const TrainSummary summary = Train(options, train, &params);
    ASSERT_NE(summary.status, TrainStatus::kFailed) << summary.message;
    results.push_back(params.data());
  }
  EXPECT_TRUE((results[0].array() == results[1].array()).all()) << "1 vs 2 threads";
  EXPECT_TRUE((results[0].array() == results[2].array()).all()) << "repeat";
  EXPECT_FALSE((results[0].array() == init.data().array()).all());
  // Initialisation is deterministic and thread independent too.
  GpParameters again(SmallConfig(), G);
  options.num_threads = 2;
  InitializeGpParameters(options, train, &again);
  EXPECT_TRUE((again.data().array() == init.data().array()).all());
}

TEST(Train, FailingGroupStopsWithClearErrorAndFiniteParameters) {
  const int G = 3;
  Synthetic s = MakeSynthetic(G);
  GpTrainingData train = Subset(s.data, s.train);
  TrainOptions options = SmallOptions();
  GpParameters params(SmallConfig(), G);
  InitializeGpParameters(options, train, &params);
  // Poison group 1's data after initialisation: every minibatch of it is non-finite.
  for (std::int64_t t = 0; t < kSplit; t += 7) train.series(1, t) = std::nanf("");
  const VectorXd group1_before = Eigen::Map<const VectorXd>(params.group(1), params.layout().size);
  options.max_consecutive_failures = 3;
  const TrainSummary summary = Train(options, train, &params);
  EXPECT_EQ(summary.status, TrainStatus::kFailed);
  EXPECT_NE(summary.message.find("group 1 failed 3 consecutive updates"), std::string::npos)
      << summary.message;
  EXPECT_EQ(summary.num_skipped_updates, 3);
  EXPECT_TRUE(params.data().allFinite());
  EXPECT_TRUE((Eigen::Map<const VectorXd>(params.group(1), params.layout().size).array() ==
               group1_before.array())
                  .all());
}

TEST(Train, KMeansFindsSeparatedClusters) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n01;
  MatrixXd truth(2, 3);
  truth << 0, 10, 0, 0, 0, 10;
  MatrixXd points(2, 300);
  for (int j = 0; j < 300; ++j) {
    // Two scalar draws (not an Eigen::Vector2d temporary, which GCC 12 with AVX flags wrongly
    // reports under -Warray-bounds).
    const double dx = n01(rng), dy = n01(rng);
    points(0, j) = truth(0, j % 3) + 0.1 * dx;
    points(1, j) = truth(1, j % 3) + 0.1 * dy;
  }
  const MatrixXd c = CalcKMeans(points, 3, 100, 9);
  for (int k = 0; k < 3; ++k) {
    double best = 1e9;
    for (int j = 0; j < 3; ++j) best = std::min(best, (c.col(j) - truth.col(k)).norm());
    EXPECT_LT(best, 0.05) << k;
  }
  // Fewer distinct points than clusters: coincident centres are pulled apart by ~1e-6 (train.h),
  // far beyond rounding (a nudge of a few ulps, 1e-16, would leave K_uu singular to working
  // precision) and still at the data.
  MatrixXd same = MatrixXd::Ones(2, 10);
  const MatrixXd c2 = CalcKMeans(same, 4, 10, 2);
  double closest = 1e300, farthest_from_data = 0.0;
  for (int a = 0; a < 4; ++a) {
    farthest_from_data = std::max(farthest_from_data, (c2.col(a) - same.col(0)).norm());
    for (int b = 0; b < a; ++b) closest = std::min(closest, (c2.col(a) - c2.col(b)).norm());
  }
  EXPECT_GT(closest, 1e-8);
  EXPECT_LT(farthest_from_data, 1e-5);
}

TEST(Train, OptionsAndDataAreChecked) {
  TrainOptions o;
  std::string error;
  EXPECT_TRUE(o.IsValid(&error));
  o.minibatch_size = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_EQ(error, "TrainOptions::minibatch_size = 0; must be > 0");
  o = TrainOptions{};
  o.warmup_epochs = 50;
  EXPECT_FALSE(o.IsValid(&error));
  GpTrainingData d;
  d.input_size = 2;
  d.output_size = 2;
  d.series = Eigen::MatrixXf::Zero(1, 10);
  d.window_starts = {0, 6, 7};
  EXPECT_FALSE(d.IsValid(&error));
  EXPECT_NE(error.find("window_starts[2] = 7"), std::string::npos) << error;
  GpParameters params(SmallConfig(), 1);
  EXPECT_THROW(Train(TrainOptions{}, d, &params), std::invalid_argument);
}

}  // namespace
}  // namespace foresight
