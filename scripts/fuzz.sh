#!/usr/bin/env bash
# Runs the libFuzzer harnesses (fuzz/) for a fixed budget each: builds them with clang into
# build-fuzz/ (ASan + UBSan + coverage, FORESIGHT_FUZZ=ON), runs each on a scratch copy of its
# seed corpus and regressions (nothing is written into fuzz/), prints executions and
# coverage per harness, and exits 1 if any harness crashed, hung (10 s) or ran out of memory
# (2 GB), keeping the input under <build>/crashes/<harness>/. Without clang++ (or its
# libFuzzer runtime) it prints why it skips and exits 0.
# Usage: scripts/fuzz.sh [--time SECONDS] [--jobs N] [--build-dir DIR]
#   --time       seconds per harness (default 20)
#   --jobs       fuzzing processes per harness (libFuzzer -fork) (default 1); the build uses nproc
#   --build-dir  an existing tree configured with FORESIGHT_FUZZ=ON (test.sh: build-asan/) to
#                build the harnesses in, instead of configuring build-fuzz/
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=20
jobs=1
build=""
while [ $# -gt 0 ]; do
  case $1 in
    --time) seconds=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --build-dir) build=${2%/}; shift 2 ;;
    -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "fuzz.sh: unknown argument '$1' (usage: scripts/fuzz.sh [--time SECONDS] [--jobs N] [--build-dir DIR])" >&2
       exit 2 ;;
  esac
done
[[ $seconds =~ ^[1-9][0-9]*$ && $jobs =~ ^[1-9][0-9]*$ ]] ||
  { echo "fuzz.sh: --time and --jobs take positive whole numbers" >&2; exit 2; }

if ! command -v clang++ >/dev/null; then
  echo "fuzz.sh: skipped: clang++ not found (Debian: clang libclang-rt-14-dev libomp-14-dev)"
  exit 0
fi
if ! echo 'extern "C" int LLVMFuzzerTestOneInput(const char*, unsigned long) { return 0; }' |
     clang++ -fsanitize=fuzzer -x c++ - -o /dev/null 2>/dev/null; then
  echo "fuzz.sh: skipped: clang++ has no libFuzzer runtime (Debian: libclang-rt-14-dev)"
  exit 0
fi

harnesses=(archive scenario model_file)
start=$(date +%s)
# ccache (when installed; FORESIGHT_CCACHE): paths hashed relative to the checkout, so that
# another clone of the same sources hits the cache.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(pwd)}" CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-true}"
configure=()
if [ -n "$build" ]; then
  # Someone else's tree (test.sh's build-asan/): only built here, never configured.
  grep -qx 'FORESIGHT_FUZZ:BOOL=ON' "$build/CMakeCache.txt" 2>/dev/null ||
    { echo "fuzz.sh: $build is not a tree configured with -DFORESIGHT_FUZZ=ON" >&2; exit 2; }
else
  build=build-fuzz
  # Debug: no -DNDEBUG, so Eigen's and our assertions stay on; the top-level CMakeLists.txt sets
  # -O1 -g1 and the sanitizers for FORESIGHT_FUZZ.
  configure=(env CXX=clang++ cmake -S . -B build-fuzz -DFORESIGHT_FUZZ=ON -DCMAKE_BUILD_TYPE=Debug
             -DFORESIGHT_BUILD_TESTS=OFF -DFORESIGHT_BUILD_BENCHMARKS=OFF)
fi
mkdir -p "$build/logs"
if ! { { [ ${#configure[@]} -eq 0 ] || "${configure[@]}"; } &&
       cmake --build "$build" -j"$(nproc 2>/dev/null || echo 2)" \
         --target "${harnesses[@]/%/_fuzz}"; } >"$build/logs/build.log" 2>&1; then
  tail -n 30 "$build/logs/build.log" >&2
  echo "fuzz.sh: the build failed (log: $build/logs/build.log)" >&2
  exit 1
fi
echo "fuzz.sh: built ${harnesses[*]} in $build/ ($(( $(date +%s) - start )) s)"

# The harnesses write every input to a file (the readers take paths): on tmpfs when there is one,
# 10x the executions per second of a disk.
base=${TMPDIR:-/tmp}
[ -d /dev/shm ] && [ -w /dev/shm ] && base=/dev/shm
scratch=$(mktemp -d "$base/foresight-fuzz.XXXXXX")
trap 'rm -rf "$scratch"' EXIT
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
root=$(pwd)
case $build in /*) build_abs=$build ;; *) build_abs=$root/$build ;; esac
failed=()
for name in "${harnesses[@]}"; do
  crashes=$build/crashes/$name
  log=$build/logs/$name.log
  mkdir -p "$scratch/corpus/$name" "$scratch/tmp/$name" "$crashes"
  # A copy: libFuzzer adds to and reduces the corpus it is given.
  cp fuzz/corpus/$name/* "$scratch/corpus/$name/"
  for f in fuzz/regressions/$name/*; do
    if [ -f "$f" ]; then cp "$f" "$scratch/corpus/$name/regression-$(basename "$f")"; fi
  done
  fork=()
  [ "$jobs" -gt 1 ] && fork=(-fork="$jobs")
  # Run in the scratch folder with TMPDIR there: the harnesses' files (fuzz_util.h) and anything
  # libFuzzer writes stay out of the repository, even when a crash ends the process.
  status=0
  (cd "$scratch/tmp/$name" &&
     TMPDIR="$scratch/tmp/$name" "$build_abs/fuzz/${name}_fuzz" "${fork[@]}" \
       -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
       -artifact_prefix="$build_abs/crashes/$name/" -print_final_stats=1 \
       "$scratch/corpus/$name") >"$log" 2>&1 || status=$?
  # The last status line: "#<executions> ... cov: <edges> ft: <features> corp: ... exec/s: <n>".
  last=$(grep -E '^#[0-9]+.*cov: ' "$log" | tail -n 1 || true)
  if [ -n "$last" ]; then
    echo "$last" | sed -E 's/^#([0-9]+):?[[:space:]]+([A-Z]+[[:space:]]+)?cov: ([0-9]+) ft: ([0-9]+) corp: ([0-9]+).* exec\/s: ([0-9]+).*/'"$name"': \1 executions, cov: \3 edges, ft: \4 features, corpus: \5 inputs, exec\/s: \6/'
  else
    echo "$name: no status line (see $log)"
  fi
  if [ "$status" -ne 0 ]; then
    failed+=("$name")
    echo "$name: FAILED (libFuzzer exit $status): $(grep -m1 -E '^(==[0-9]+== ?ERROR|SUMMARY|fuzz:)' "$log" || true)"
    echo "$name: the input is in $crashes/ (log: $log); once fixed, keep it in fuzz/regressions/$name/"
  fi
done

if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz.sh: ${#failed[@]} harness(es) failed: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz.sh: no crash, hang or out-of-memory in ${#harnesses[@]} harnesses x $seconds s ($(( $(date +%s) - start )) s)"
