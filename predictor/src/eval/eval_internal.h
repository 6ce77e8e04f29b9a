// What the protocols of evaluate.cc and evaluate_p1g.cc share: the parallel loop over windows
// and the selection's description.
#pragma once

#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/evaluation.h"

namespace foresight::internal {

using Clock = std::chrono::steady_clock;

inline double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

/// Runs body(w, &state) for every w in [0, count) over options.num_threads threads, reports
/// progress, and rethrows the first exception after the loop. Each thread gets its own state
/// from make_state(); merge(state) is called once per thread, serialised.
template <typename State, typename MakeState, typename Body, typename Merge>
void ParallelOverWindows(int count, const EvaluationOptions& options, MakeState&& make_state,
                         Body&& body, Merge&& merge) {
  const Clock::time_point start = Clock::now();
  std::atomic<int> done{0};
  std::exception_ptr failure;
  std::mutex mutex;
  double last_report = -1.0;
#pragma omp parallel num_threads(options.num_threads)
  {
    State state = make_state();
#pragma omp for schedule(dynamic, 1)
    for (int w = 0; w < count; ++w) {
      bool failed;
      {
        std::lock_guard<std::mutex> lock(mutex);
        failed = static_cast<bool>(failure);
      }
      if (failed) continue;
      try {
        body(w, &state);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!failure) failure = std::current_exception();
        continue;
      }
      const int d = ++done;
      if (options.progress) {
        std::lock_guard<std::mutex> lock(mutex);
        const double elapsed = SecondsSince(start);
        if (d == count || elapsed - last_report >= 0.5) {
          last_report = elapsed;
          options.progress(d, count, elapsed / d * (count - d));
        }
      }
    }
    std::lock_guard<std::mutex> lock(mutex);
    if (!failure) merge(state);
  }
  if (failure) std::rethrow_exception(failure);
}

/// The selection in numbers (SelectionInfo) with num_windows evaluated.
SelectionInfo MakeSelectionInfo(const MotionSet& test_set, const TestWindowSelection& selection,
                                int num_windows);

}  // namespace foresight::internal
