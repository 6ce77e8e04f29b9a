// Benchmarks of the archive reader (predictor/src/motion/motion_io.cc): parse throughput of
// archive text from memory, reading a .txt.gz file (gunzip + parse), and loading all of P1's
// training subjects. Throughput is reported as bytes_per_second of decompressed text.
//
//   build/bench/motion_io_bench --benchmark_filter=Parse --benchmark_min_time=1
#include <benchmark/benchmark.h>
#include <zlib.h>

#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/motion_io.h"

namespace foresight {
namespace {

std::filesystem::path Walking1Gz() {
  return std::filesystem::path(FORESIGHT_BENCH_SHARED_DIR) / "data" / "h3.6m" / "dataset" / "S1" /
         "walking_1.txt.gz";
}

// The decompressed text of S1/walking_1 (3.7 MB), read with zlib's own gz reader.
const std::string& Walking1Text() {
  static const std::string text = [] {
    gzFile f = gzopen(Walking1Gz().c_str(), "rb");
    if (f == nullptr) throw std::runtime_error("cannot open " + Walking1Gz().string());
    std::string out;
    char buffer[1 << 16];
    int n;
    while ((n = gzread(f, buffer, sizeof buffer)) > 0) out.append(buffer, n);
    gzclose(f);
    return out;
  }();
  return text;
}

void BM_ParseArchiveText(benchmark::State& state) {
  const std::string& text = Walking1Text();
  for (auto _ : state) {
    Eigen::MatrixXd values = ParseArchiveText(text, "S1/walking_1.txt");
    benchmark::DoNotOptimize(values.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(text.size()));
  state.counters["frames"] = 3476;
}
BENCHMARK(BM_ParseArchiveText)->Unit(benchmark::kMillisecond);

void BM_ReadArchiveFileGz(benchmark::State& state) {
  const std::string& text = Walking1Text();
  const auto path = Walking1Gz();
  for (auto _ : state) {
    Eigen::MatrixXd values = ReadArchiveFile(path);
    benchmark::DoNotOptimize(values.data());
  }
  // Bytes of text produced (the .gz is about half as large).
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(text.size()));
}
BENCHMARK(BM_ReadArchiveFileGz)->Unit(benchmark::kMillisecond);

// All of P1's training subjects (130 files, ~150k frames at 25 Hz) with 1 or 2 threads.
void BM_LoadP1Training(benchmark::State& state) {
  const auto root = std::filesystem::path(FORESIGHT_BENCH_SHARED_DIR) / "data" / "h3.6m";
  LoadOptions options;
  options.num_threads = static_cast<int>(state.range(0));
  long frames = 0;
  for (auto _ : state) {
    const MotionSet set = LoadMotions(root, TrainingSubjects(Protocol::kP1), options);
    frames = set.num_frames();
    benchmark::DoNotOptimize(frames);
  }
  state.counters["frames_25hz"] = static_cast<double>(frames);
}
BENCHMARK(BM_LoadP1Training)->Arg(1)->Arg(2)->Iterations(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace foresight
