#!/usr/bin/env bash
# Installs the Debian packages the program needs (only what is missing) and builds the program
# and its libraries in Release into build/: what the README's first command needs, no more.
# scripts/test.sh installs the test tools and builds the rest (tests, benchmarks, bindings).
# Idempotent: a second run only rebuilds what changed.
# Usage: scripts/setup.sh [extra cmake -D options...]
set -euo pipefail
cd "$(dirname "$0")/.."

# GoogleTest and Google Benchmark are here, not in test.sh's list, because the build folder is
# configured once with its tests and benchmarks; both are small header/static packages.
scripts/install_packages.sh setup \
  g++ cmake make pkg-config git ccache \
  libeigen3-dev zlib1g-dev libcli11-dev nlohmann-json3-dev \
  libmujoco-dev libqhull-dev libosmesa6-dev libyaml-cpp-dev \
  libgtest-dev libgmock-dev libbenchmark-dev \
  ffmpeg python3 python3-matplotlib

# ccache (when installed; FORESIGHT_CCACHE): paths hashed relative to the checkout, so that
# another clone of the same sources hits the cache.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(pwd)}" CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-true}"
jobs=$(nproc 2>/dev/null || echo 2)
start=$(date +%s)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build build -j"$jobs" --target foresight
echo "setup: built build/foresight in $(( $(date +%s) - start )) s"
