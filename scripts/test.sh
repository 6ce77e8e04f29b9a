#!/usr/bin/env bash
# The test command: installs the test tools, builds everything (scripts/setup.sh builds the
# program, then the rest here), runs the whole suite with ctest, then builds and runs it once
# more under AddressSanitizer + UndefinedBehaviorSanitizer in build-asan/. Exits non-zero on any
# failure.
set -euo pipefail
cd "$(dirname "$0")/.."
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
echo "== build (tests, benchmarks, bindings) =="
cmake --build build -j"$jobs"
echo "== tests (Release, build/) =="
ctest --test-dir build --output-on-failure -j"$jobs"

echo "== tests (AddressSanitizer + UndefinedBehaviorSanitizer, build-asan/) =="
# -O1 -g1 (line tables: stack traces keep file:line) compiles in about half the time of -O2 -g,
# which dominates this script's run time; the sanitizers find the same faults.
# No Python module: its tests are no_sanitizer (an uninstrumented interpreter).
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFORESIGHT_SANITIZE=ON \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DFORESIGHT_BUILD_BENCHMARKS=OFF \
  -DFORESIGHT_BUILD_PYTHON=OFF >/dev/null
cmake --build build-asan -j"$jobs"
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
# Left out under the sanitizers, each a slow repeat of code the suite covers there on smaller
# inputs (together 5.5 of the 8 min this step took): eval on 1 and 2 threads, training twice,
# the quick P1 evaluation, a real training slice, info's parameter counts of every model, the
# side-by-side video, and the two Chromium page loads (the pages are written under the sanitizers
# by RunReportTest and the sweep tests).
asan_skip='^(DeterminismTest\.EvalDoesNotDependOnTheThreadCount|DeterminismTest\.TrainRepeatsExactly'
asan_skip+='|cli_eval_p1_quick|cli_info_json_counts|TrainingDataTest\.TrainingOnARealSliceBeatsZeroVelocity'
asan_skip+='|CompareTest\.SmokeUnderReactiveAndGp|ReportBrowserTest\..*)$'
ctest --test-dir build-asan --output-on-failure -j"$jobs" -LE no_sanitizer -E "$asan_skip"

echo "== fuzzing (libFuzzer, 20 s per harness; scripts/fuzz.sh --time N for longer) =="
scripts/fuzz.sh --time 20

echo "test.sh: all suites passed in $(( $(date +%s) - start )) s"
