// Benchmarks of the batched GP (gp-model.md 7) at the P1 default sizes: G = 96, B = 2048,
// M = 25, H = 12, F = 50, L = 3, on synthetic data.
//   build/bench/gp_bench --benchmark_min_time=2
// BM_TrainIterations: Train() on 10 minibatches (one epoch of 10 iterations), all threads;
//   the reported time / 10 is one training iteration (the target: <= 0.2 s on 2 cores).
// BM_GroupElboAndStep: one group's ELBO + gradients + NG step, one thread.
// BM_Forecast96: forecast (mean + covariance factor) of all 96 groups for one window, one
//   thread (the target: < 1 ms).
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <random>
#include <vector>

#include "foresight/predictor/allocator.h"
#include "foresight/predictor/gp.h"
#include "foresight/predictor/train.h"

namespace foresight {
namespace {

// Allocate as the foresight program does (allocator.h), so the numbers are what users get.
[[maybe_unused]] const bool kAllocatorConfigured = (ConfigureAllocatorForBatchWork(), true);

constexpr int kGroups = 96, kBatch = 2048, kIterations = 10;

GpTrainingData MakeData(int groups, std::int64_t windows) {
  GpConfig config;
  GpTrainingData data;
  data.input_size = config.input_size;
  data.output_size = config.output_size;
  const std::int64_t T = windows + config.input_size + config.output_size;
  data.series.resize(groups, T);
  std::mt19937_64 rng(1);
  std::normal_distribution<float> n01;
  for (int g = 0; g < groups; ++g) {
    float x = 0, v = 0;
    for (std::int64_t t = 0; t < T; ++t) {
      v = 0.98f * v + 0.05f * n01(rng);
      x = 0.995f * x + v;
      data.series(g, t) = x;
    }
  }
  for (std::int64_t w = 0; w < windows; ++w) data.window_starts.push_back(w);
  return data;
}

void BM_TrainIterations(benchmark::State& state) {
  const GpTrainingData data = MakeData(kGroups, std::int64_t{kBatch} * kIterations);
  GpConfig config;
  TrainOptions options;
  options.max_epochs = 1;
  options.warmup_epochs = 0;
  options.num_threads = static_cast<int>(state.range(0));
  GpParameters init(config, kGroups);
  InitializeGpParameters(options, data, &init);
  for (auto _ : state) {
    GpParameters params = init;
    const TrainSummary summary = Train(options, data, &params);
    if (summary.status == TrainStatus::kFailed) state.SkipWithError(summary.message.c_str());
    benchmark::DoNotOptimize(params.data().data());
  }
  state.counters["s_per_iteration"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * kIterations,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_TrainIterations)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_GroupElboAndStep(benchmark::State& state) {
  Eigen::setNbThreads(1);
  const GpTrainingData data = MakeData(1, 20000);
  GpConfig config;
  config.whitened = state.range(0) == 1;
  TrainOptions options;
  GpParameters params(config, 1);
  InitializeGpParameters(options, data, &params);
  GpWorkspace ws(config, kBatch);
  std::vector<std::int64_t> batch(kBatch);
  for (int j = 0; j < kBatch; ++j) batch[j] = (j * 7919) % 20000;
  GatherWindows(data, 0, batch, ws.x, ws.y);
  std::vector<double> grad(params.layout().size);
  const Eigen::MatrixXd X = ws.x, Y = ws.y;
  for (auto _ : state) {
    const GpEvalStatus st =
        CalcGroupElbo(config, params.layout(), params.group(0), X, Y, 140000, &ws, grad.data());
    ApplyNaturalGradientStep(config, params.layout(), 0.4, &ws, params.group(0));
    benchmark::DoNotOptimize(st.ok);
  }
}
BENCHMARK(BM_GroupElboAndStep)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

void BM_Forecast96(benchmark::State& state) {
  Eigen::setNbThreads(1);
  const GpTrainingData data = MakeData(kGroups, 5000);
  GpConfig config;
  TrainOptions options;
  GpParameters params(config, kGroups);
  InitializeGpParameters(options, data, &params);
  const GpPredictor predictor(params);
  std::vector<GpPrediction> out(kGroups, GpPrediction(config));
  Eigen::MatrixXd X(config.input_size, kGroups), Y(config.output_size, 1);
  for (int g = 0; g < kGroups; ++g) {
    const std::int64_t w = 1234;
    GatherWindows(data, g, std::span<const std::int64_t>(&w, 1), X.col(g), Y);
  }
  for (auto _ : state) {
    for (int g = 0; g < kGroups; ++g) predictor.Predict(g, X.col(g), &out[g]);
    benchmark::DoNotOptimize(out[kGroups - 1].mean.data());
  }
}
BENCHMARK(BM_Forecast96)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace foresight
