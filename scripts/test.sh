#!/usr/bin/env bash
# The test command: installs and builds (scripts/setup.sh), runs the whole GoogleTest suite with
# ctest, then builds and runs it once more under AddressSanitizer + UndefinedBehaviorSanitizer in
# build-asan/. Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)
start=$(date +%s)

scripts/setup.sh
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

echo "test.sh: all suites passed in $(( $(date +%s) - start )) s"
