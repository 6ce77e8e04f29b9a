#!/usr/bin/env bash
# The CMake package end to end (ctest install_package, label install; tests/CMakeLists.txt):
#   1. cmake --install BUILD --prefix SCRATCH/prefix, and the files the package must hold;
#   2. SCRATCH/prefix/bin/foresight --version is the package version;
#   3. the consumer project (tests/install/consumer) configured against the prefix alone
#      (find_package(Foresight), -DCMAKE_PREFIX_PATH), built, and run on the archive: it
#      forecasts one window with the installed default model and reads the installed scenario;
#   4. the installed program runs scenarios/smoke.yaml from another working directory, once as
#      is (the source tree is there, so it is used first) and once with
#      FORESIGHT_IGNORE_SOURCE_TREE=1, where the model and the plot script must come from
#      SCRATCH/prefix/share/foresight;
#   5. with PYTHON and PYTHON_DIR (the build has the Python module): the installed module, imported
#      from SCRATCH/prefix/PYTHON_DIR with FORESIGHT_IGNORE_SOURCE_TREE=1, finds the installed
#      default model and scenarios and forecasts one window with them.
# Usage: install_test.sh BUILD_DIR SOURCE_DIR DATA_ROOT SCRATCH CMAKE CXX_COMPILER
#                        [PYTHON PYTHON_DIR]
set -euo pipefail
build=$1 source=$2 data=$3 scratch=$4 cmake=$5 cxx=$6 python=${7:-} python_dir=${8:-}
prefix=$scratch/prefix
fail() { echo "install_test: FAIL: $*" >&2; exit 1; }
# Runs a command quietly; prints its output if it fails.
quiet() {
  local log=$scratch/last.log
  if ! "$@" >"$log" 2>&1; then cat "$log" >&2; fail "$*"; fi
}

rm -rf "$scratch"
mkdir -p "$scratch/cwd"
SECONDS=0

quiet "$cmake" --install "$build" --prefix "$prefix"
for f in bin/foresight lib/cmake/Foresight/ForesightConfig.cmake \
         lib/cmake/Foresight/ForesightConfigVersion.cmake lib/cmake/Foresight/ForesightTargets.cmake \
         lib/libforesight_motion.a lib/libforesight_sim.a \
         include/foresight/predictor/forecast.h include/foresight/sim/run.h \
         share/foresight/models/p1_6d.fsgp share/foresight/scripts/plot_timeline.py \
         share/foresight/scripts/foresight_plot.py share/foresight/scenarios/smoke.yaml; do
  [[ -e $prefix/$f ]] || fail "not installed: $f"
done
# Every shipped model, plot script and scenario (scenarios/eval/ too).
for spec in "models -name *.fsgp" "scripts -name *.py" "scenarios -name *.yaml"; do
  read -r dir flag pattern <<<"$spec"
  diff <(cd "$source/$dir" && find . "$flag" "$pattern" | sort) \
       <(cd "$prefix/share/foresight/$dir" && find . "$flag" "$pattern" | sort) >&2 ||
    fail "share/foresight/$dir differs from $dir/ (above)"
done
echo "installed into $prefix"

version=$(sed -n 's/^set(PACKAGE_VERSION "\(.*\)")$/\1/p' "$prefix/lib/cmake/Foresight/ForesightConfigVersion.cmake")
got=$("$prefix/bin/foresight" --version)
[[ $got == "foresight $version" ]] || fail "--version: '$got', expected 'foresight $version'"
echo "$got"

quiet "$cmake" -S "$source/tests/install/consumer" -B "$scratch/consumer" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_CXX_COMPILER="$cxx"
quiet "$cmake" --build "$scratch/consumer" -j2
out=$("$scratch/consumer/consumer" "$data") || fail "consumer: $out"
echo "$out"
grep -q "^forecast: [0-9]* steps x [0-9]* groups, 32 joint positions per step, finite$" <<<"$out" || fail "consumer output"
grep -q "^scenario smoke: S9/directions_1" <<<"$out" || fail "consumer output"

# The installed program from another working directory; $1: run folder, rest: environment.
run_installed() {
  local run=$1
  shift
  (cd "$scratch/cwd" && quiet env "$@" "$prefix/bin/foresight" run "$source/scenarios/smoke.yaml" \
     --no-video --data "$data" --out "$run")
  [[ -f $run/summary.json && -f $run/report.html ]] || fail "$run: no summary.json or report.html"
  if /usr/bin/python3 -c 'import matplotlib' 2>/dev/null; then
    [[ -f $run/timeline.png ]] || fail "$run: no timeline.png (plot script not found?)"
  fi
}
run_installed "$scratch/run"
run_installed "$scratch/run_installed" FORESIGHT_IGNORE_SOURCE_TREE=1
model=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["prediction"]["model"])' \
  "$scratch/run_installed/summary.json")
[[ $model == "$prefix/share/foresight/models/p1_6d.fsgp" ]] || fail "installed run used model $model"
echo "installed program ran smoke.yaml from $scratch/cwd (model $model)"

if [[ -n $python ]]; then
  compgen -G "$prefix/$python_dir/foresight*.so" >/dev/null ||
    fail "not installed: $python_dir/foresight*.so"
  out=$(cd "$scratch/cwd" && FORESIGHT_IGNORE_SOURCE_TREE=1 PYTHONPATH="$prefix/$python_dir" \
        "$python" - "$prefix" "$data" 2>&1 <<'EOF'
import pathlib, sys
import foresight
prefix, data = pathlib.Path(sys.argv[1]), sys.argv[2]
share = prefix / "share" / "foresight"
assert pathlib.Path(foresight.__file__).is_relative_to(prefix), foresight.__file__
assert foresight.default_model_path() == share / "models" / "p1_6d.fsgp", foresight.default_model_path()
assert foresight.share_dir("scenarios") == share / "scenarios", foresight.share_dir("scenarios")
p = foresight.Predictor()
a = foresight.downsample_to_25hz(foresight.read_motion("S9", "walking", 1, data=data))
f = p.forecast(a[:p.num_input_frames])
occ = p.occupancy_linearized(f, a[p.num_input_frames - 1])
s = foresight.load_scenario(foresight.share_dir("scenarios") / "smoke.yaml", data=data)
print(f"installed module {foresight.__file__}: {f.num_steps} steps x {f.num_groups} groups, "
      f"occupancy {occ.mean_p_HJ.shape}, scenario {s.name}, model {p.path}")
EOF
  ) || fail "installed Python module: $out"
  echo "$out"
fi
echo "install_test: ok in $SECONDS s"
