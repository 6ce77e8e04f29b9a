#!/usr/bin/env bash
# Installs every Debian package Foresight needs (only what is missing; apt-get update first) and
# builds the project in Release into build/. Idempotent: a second run only rebuilds what changed.
# Usage: scripts/setup.sh [extra cmake -D options...]
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  g++ cmake make pkg-config git
  libeigen3-dev zlib1g-dev libcli11-dev nlohmann-json3-dev
  libmujoco-dev libqhull-dev libosmesa6-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  ffmpeg python3 python3-matplotlib
  chromium  # headless, for the test that opens report.html as a person would (issue 14)
  slurm-wlm munge  # the one-node cluster of the sweep's Slurm test (issue 11)
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build build -j"$jobs"
echo "setup: built build/foresight"
