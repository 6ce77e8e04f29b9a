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
# tests (issue 14), a one-node Slurm cluster for the sweep's (issue 11), pybind11 and pytest for
# the Python module (issue 13), clang's libFuzzer for the harnesses (issue 12).
scripts/install_packages.sh test \
  chromium slurm-wlm munge pybind11-dev python3-dev python3-pybind11 python3-pytest python3-numpy \
  clang libclang-rt-14-dev libomp-14-dev
scripts/setup.sh
echo "== build (tests, benchmarks, bindings) =="
cmake --build build -j"$jobs"
echo "== tests (Release, build/) =="
ctest --test-dir build --output-on-failure -j"$jobs"

echo "== tests (AddressSanitizer + UndefinedBehaviorSanitizer, build-asan/) =="
# -O1 -g1 (line tables: stack traces keep file:line) compiles in about half the time of -O2 -g,
# which dominates this script's run time; the sanitizers find the same faults.
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFORESIGHT_SANITIZE=ON \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DFORESIGHT_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build build-asan -j"$jobs"
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
ctest --test-dir build-asan --output-on-failure -j"$jobs" -LE no_sanitizer

echo "== fuzzing (libFuzzer, 20 s per harness; scripts/fuzz.sh --time N for longer) =="
scripts/fuzz.sh --time 20

echo "test.sh: all suites passed in $(( $(date +%s) - start )) s"
