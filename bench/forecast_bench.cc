// Forecast latency (issue 3 "Speed"): CalcForecast for all 96 groups of one window (target
// < 1 ms on one core) and CalcOccupancy with 200 samples through FK (target < 5 ms), against
// CalcOccupancyLinearized (no samples).
// The model has the P1 default sizes (H 12, F 50, L 3, M 25) with random parameters: the cost
// does not depend on their values.
//   build/bench/forecast_bench --benchmark_min_time=1
#include <benchmark/benchmark.h>
#include <omp.h>

#include <random>

#include "foresight/predictor/allocator.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/forecast.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {
namespace {

// Allocate as the foresight program does (allocator.h), so the numbers are what users get.
[[maybe_unused]] const bool kAllocatorConfigured = (ConfigureAllocatorForBatchWork(), true);

const std::filesystem::path kDataRoot =
    std::filesystem::path(FORESIGHT_BENCH_SHARED_DIR) / "data" / "h3.6m";

struct Fixture {
  Fixture() {
    MotionSet set;
    set.motions.push_back(DownsampleTo25Hz(ReadMotion(kDataRoot, SequenceId{"S1", "walking", 1})));
    PredictorModel model;
    model.norm = CalcFeatureNormalization(Representation::kSixD, set);
    model.window = WindowOptions{12, 50, 1};
    model.params = GpParameters(GpConfig{}, model.norm.num_groups());
    std::mt19937_64 rng(1);
    std::normal_distribution<double> normal(0.0, 1.0);
    for (int g = 0; g < model.params.num_groups(); ++g) {
      GpBlockView v = model.params.view(g);
      v.Z(0) = Eigen::MatrixXd::NullaryExpr(12, 25, [&] { return normal(rng); });
      v.W() = Eigen::MatrixXd::NullaryExpr(3, 50, [&] { return 0.3 * normal(rng); });
      v.m() = Eigen::MatrixXd::NullaryExpr(25, 3, [&] { return normal(rng); });
      v.rho_t().setConstant(-4.0);
    }
    predictor = std::make_unique<MotionPredictor>(std::move(model));
    past = set.motions[0].values.middleCols(300, 12);
  }
  std::unique_ptr<MotionPredictor> predictor;
  Eigen::MatrixXd past;
};

const Fixture& GetFixture() {
  static const Fixture fixture;
  return fixture;
}

void BM_Forecast96Groups(benchmark::State& state) {
  omp_set_num_threads(1);
  const Fixture& f = GetFixture();
  for (auto _ : state) benchmark::DoNotOptimize(f.predictor->CalcForecast(f.past));
}
BENCHMARK(BM_Forecast96Groups)->Unit(benchmark::kMicrosecond);

void BM_Occupancy200Samples(benchmark::State& state) {
  omp_set_num_threads(1);
  const Fixture& f = GetFixture();
  const Forecast forecast = f.predictor->CalcForecast(f.past);
  const SamplingOptions options{static_cast<int>(state.range(0)), SamplingMode::kCoherent, 1};
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.predictor->CalcOccupancy(forecast, f.past.col(11), options));
  }
}
BENCHMARK(BM_Occupancy200Samples)->Arg(200)->Unit(benchmark::kMillisecond);

// The same occupancy without samples (issue 10: one prediction update under 3 ms).
void BM_OccupancyLinearized(benchmark::State& state) {
  omp_set_num_threads(1);
  const Fixture& f = GetFixture();
  const Forecast forecast = f.predictor->CalcForecast(f.past);
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.predictor->CalcOccupancyLinearized(forecast, f.past.col(11)));
  }
}
BENCHMARK(BM_OccupancyLinearized)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace foresight

namespace foresight {
namespace {

// 1000 feature trajectories (what one P1 evaluation window draws), and their positions.
void BM_SampleFeatures(benchmark::State& state) {
  omp_set_num_threads(1);
  const Fixture& f = GetFixture();
  const Forecast forecast = f.predictor->CalcForecast(f.past);
  const SamplingOptions options{static_cast<int>(state.range(0)), SamplingMode::kCoherent, 1};
  for (auto _ : state) benchmark::DoNotOptimize(f.predictor->SampleFeatures(forecast, options));
}
BENCHMARK(BM_SampleFeatures)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_SamplePositions(benchmark::State& state) {
  omp_set_num_threads(1);
  const Fixture& f = GetFixture();
  const Forecast forecast = f.predictor->CalcForecast(f.past);
  const SamplingOptions options{static_cast<int>(state.range(0)), SamplingMode::kCoherent, 1};
  for (auto _ : state) benchmark::DoNotOptimize(f.predictor->SamplePositions(forecast, options));
}
BENCHMARK(BM_SamplePositions)->Arg(1000)->Unit(benchmark::kMillisecond);

// The evaluation's path: the 16 kept joints of 1000 samples straight from the sampler.
void BM_SampleJointPositions(benchmark::State& state) {
  omp_set_num_threads(1);
  const Fixture& f = GetFixture();
  const Forecast forecast = f.predictor->CalcForecast(f.past);
  const int n = static_cast<int>(state.range(0));
  const SamplingOptions options{n, SamplingMode::kCoherent, 1};
  const auto kept = KeptJoints();
  std::vector<double> out(static_cast<std::size_t>(n) * forecast.num_steps * kept.size() * 3);
  for (auto _ : state) {
    f.predictor->SampleJointPositions(forecast, options, kept, out);
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_SampleJointPositions)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace foresight
