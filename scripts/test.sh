#!/usr/bin/env bash
# The test command: installs the test tools, builds everything (scripts/setup.sh builds the
# program, then the rest here), runs the whole suite with ctest, then builds and runs it once
# more under AddressSanitizer + UndefinedBehaviorSanitizer in build-asan/, and fuzzes the input
# readers with the libFuzzer harnesses built in that same tree (clang; without clang, build-asan/
# is a GCC tree and scripts/fuzz.sh says why it skips). Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
# ccache (when installed; FORESIGHT_CCACHE): paths hashed relative to the checkout, so that
# another clone of the same sources hits the cache.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(pwd)}" CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-true}"
jobs=$(nproc 2>/dev/null || echo 2)
start=$(date +%s)

# The test tools (the program's own packages come with setup.sh): headless Chromium for the page
# tests (issue 14), a one-node Slurm cluster and GNU parallel for the sweep's (issue 11),
# pybind11 and pytest for the Python module (issue 13), clang's libFuzzer for the harnesses
# (issue 12).
scripts/install_packages.sh test \
  chromium slurm-wlm munge parallel pybind11-dev python3-dev python3-pybind11 python3-pytest python3-numpy \
  clang libclang-rt-14-dev libomp-14-dev
scripts/setup.sh
echo "== build (tests, benchmarks, bindings) == (at $(( $(date +%s) - start )) s)"
cmake --build build -j"$jobs"
echo "== tests (Release, build/) == (at $(( $(date +%s) - start )) s)"
ctest --test-dir build --output-on-failure -j"$jobs"

echo "== build (AddressSanitizer + UndefinedBehaviorSanitizer, build-asan/) == (at $(( $(date +%s) - start )) s)"
# One tree for the suite under the sanitizers and for the fuzzing: with clang and its libFuzzer
# runtime, FORESIGHT_FUZZ adds the harnesses (and coverage instrumentation) to the sanitized tests,
# so scripts/fuzz.sh needs no third build. Debug: no -DNDEBUG, so Eigen's and our assertions stay
# on (build/ runs the suite with them off); FORESIGHT_FUZZ sets -O1 -g1 (line tables: stack traces
# keep file:line), about half the compile time of -O2 -g, and the sanitizers find the same faults.
# Without clang: GCC, -O1 -g1 -DNDEBUG as before, and no harnesses.
# No Python module: its tests are no_sanitizer (an uninstrumented interpreter).
if command -v clang++ >/dev/null &&
   echo 'extern "C" int LLVMFuzzerTestOneInput(const char*, unsigned long) { return 0; }' |
     clang++ -fsanitize=fuzzer -x c++ - -o /dev/null 2>/dev/null; then
  asan_cxx=$(command -v clang++)
  asan_flags=(-DCMAKE_BUILD_TYPE=Debug -DFORESIGHT_FUZZ=ON)
else
  asan_cxx=$(command -v g++ || command -v c++)
  asan_flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DFORESIGHT_FUZZ=OFF
              -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG")
fi
# A tree configured with another compiler is configured afresh (CMake keeps the first one).
if [ -f build-asan/CMakeCache.txt ] &&
   ! grep -qx "CMAKE_CXX_COMPILER:[A-Z]*=$asan_cxx" build-asan/CMakeCache.txt; then
  rm -rf build-asan
fi
cmake -S . -B build-asan -DCMAKE_CXX_COMPILER="$asan_cxx" -DFORESIGHT_SANITIZE=ON "${asan_flags[@]}" \
  -DFORESIGHT_BUILD_BENCHMARKS=OFF -DFORESIGHT_BUILD_PYTHON=OFF >/dev/null
cmake --build build-asan -j"$jobs"
echo "== tests (AddressSanitizer + UndefinedBehaviorSanitizer, build-asan/) == (at $(( $(date +%s) - start )) s)"
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
# Left out under the sanitizers, each a slow repeat of code the suite covers there on smaller
# inputs (together 5.5 of the 8 min this step took): eval on 1 and 2 threads, training twice,
# the quick P1 evaluation, a real training slice, info's parameter counts of every model, the
# side-by-side video, the scale mixture's coverage through 200 samples per window (6 min under
# ASan; the sampler's mixture is tested there by ForecastTest), and the two Chromium page loads
# (the pages are written under the sanitizers by RunReportTest and the sweep tests).
asan_skip='^(DeterminismTest\.EvalDoesNotDependOnTheThreadCount|DeterminismTest\.TrainRepeatsExactly'
asan_skip+='|cli_eval_p1_quick|cli_info_json_counts|TrainingDataTest\.TrainingOnARealSliceBeatsZeroVelocity'
asan_skip+='|CompareTest\.SmokeUnderReactiveAndGp|CalibrationTest\.ScaleMixtureSamplesCover.*'
asan_skip+='|ReportBrowserTest\..*)$'
ctest --test-dir build-asan --output-on-failure -j"$jobs" -LE no_sanitizer -E "$asan_skip"

echo "== fuzzing (libFuzzer, 20 s per harness; scripts/fuzz.sh --time N for longer) == (at $(( $(date +%s) - start )) s)"
scripts/fuzz.sh --time 20 --build-dir build-asan

echo "test.sh: all suites passed in $(( $(date +%s) - start )) s"
