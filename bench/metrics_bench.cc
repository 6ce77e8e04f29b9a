// Benchmarks of the P1 metrics (predictor/src/metrics/) at the evaluation's real size: one window
// is 1000 samples x 50 frames x 16 kept joints; the full P1 evaluation has 2137 windows.
//   build/bench/metrics_bench --benchmark_min_time=1
// Items per second = windows per second (per thread for the serial benchmarks).
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "foresight/predictor/allocator.h"
#include "foresight/predictor/metrics.h"

namespace foresight {
namespace {

// Allocate as the foresight program does (allocator.h), so the numbers are what users get.
[[maybe_unused]] const bool kAllocatorConfigured = (ConfigureAllocatorForBatchWork(), true);

constexpr int kSamples = 1000;
constexpr int kFrames = 50;
constexpr int kJoints = 16;

/// A random-walk window shaped like FK output: spread growing with the horizon, hips fixed.
void MakeWindow(unsigned seed, PositionSamples* samples, PositionTrajectory* truth) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  *samples = PositionSamples(kSamples, kFrames, kJoints);
  *truth = PositionTrajectory(kFrames, kJoints);
  std::vector<double> base(kJoints * 3);
  for (double& b : base) b = 0.3 * normal(rng);
  for (int s = 0; s < kSamples; ++s) {
    std::vector<double> p = base;
    for (int t = 0; t < kFrames; ++t) {
      for (int j = 0; j < kJoints; ++j) {
        for (int c = 0; c < 3; ++c) {
          const bool hip = j == 0 || j == 3;
          if (!hip) p[3 * j + c] += 0.01 * normal(rng);
          (*samples)(s, t, j, c) = p[3 * j + c];
          if (s == 0) (*truth)(t, j, c) = p[3 * j + c] + (hip ? 0.0 : 0.005 * normal(rng));
        }
      }
    }
  }
}

struct Window {
  Window() { MakeWindow(7, &samples, &truth); }
  PositionSamples samples;
  PositionTrajectory truth;
};

const Window& TheWindow() {
  static const Window window;
  return window;
}

void BM_KdeNllPerJoint(benchmark::State& state) {
  const Window& w = TheWindow();
  for (auto _ : state) benchmark::DoNotOptimize(CalcKdeNllPerJoint(w.samples, w.truth));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_KdeNllPerJoint)->Unit(benchmark::kMillisecond);

void BM_CrpsFirst50(benchmark::State& state) {
  const Window& w = TheWindow();
  for (auto _ : state) benchmark::DoNotOptimize(CalcCrpsPerCoordinate(w.samples, w.truth, 50));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_CrpsFirst50)->Unit(benchmark::kMillisecond);

void BM_CoverageIndicators95(benchmark::State& state) {
  const Window& w = TheWindow();
  for (auto _ : state) benchmark::DoNotOptimize(CalcCoverageIndicators(w.samples, w.truth, 0.95));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_CoverageIndicators95)->Unit(benchmark::kMillisecond);

void BM_SampleQuantile(benchmark::State& state) {
  const Window& w = TheWindow();
  for (auto _ : state) benchmark::DoNotOptimize(CalcSampleQuantiles(w.samples, 0.975));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SampleQuantile)->Unit(benchmark::kMillisecond);

void BM_TrajectoryMetrics2sUpsampled(benchmark::State& state) {
  const Window& w = TheWindow();
  for (auto _ : state) benchmark::DoNotOptimize(CalcTrajectoryMetrics(w.samples, w.truth, 50));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TrajectoryMetrics2sUpsampled)->Unit(benchmark::kMillisecond);

/// Everything P1 computes for one window (KDE NLL, CRPS, coverage at 3 levels, ADE/FDE/APD at
/// 1 s and 2 s, raw and upsampled), serially.
void BM_ProbabilisticWindow(benchmark::State& state) {
  const Window& w = TheWindow();
  for (auto _ : state) {
    benchmark::DoNotOptimize(CalcProbabilisticWindowMetrics(w.samples, w.truth));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ProbabilisticWindow)->Unit(benchmark::kMillisecond);

/// A batch of 8 windows over all OpenMP threads (set OMP_NUM_THREADS): wall time per batch.
void BM_ProbabilisticBatchOf8(benchmark::State& state) {
  const Window& w = TheWindow();
  const std::vector<PositionSamples> samples(8, w.samples);
  const std::vector<PositionTrajectory> truths(8, w.truth);
  for (auto _ : state) {
    benchmark::DoNotOptimize(CalcProbabilisticWindowMetricsBatch(samples, truths));
  }
  state.SetItemsProcessed(8 * state.iterations());
}
BENCHMARK(BM_ProbabilisticBatchOf8)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace foresight
