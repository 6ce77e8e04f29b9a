#!/usr/bin/env bash
# Installs the Debian packages named on the command line that are not installed yet (apt-get
# update first, only when something is missing). apt's and dpkg's output goes to a log file
# (shown only if the install fails), so a fresh machine sees two lines, not hundreds.
# Usage: scripts/install_packages.sh LABEL PACKAGE...
set -euo pipefail
label=$1
shift
missing=()
for p in "$@"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
log=$(mktemp /tmp/foresight-apt.XXXXXX.log)
echo "$label: installing ${#missing[@]} Debian packages: ${missing[*]} (apt log: $log)"
start=$(date +%s)
if ! { $SUDO apt-get update -qq &&
       DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
         "${missing[@]}"; } >"$log" 2>&1; then
  tail -n 30 "$log" >&2
  echo "$label: apt-get failed; the whole log is $log" >&2
  exit 1
fi
echo "$label: installed in $(( $(date +%s) - start )) s"
rm -f "$log"
