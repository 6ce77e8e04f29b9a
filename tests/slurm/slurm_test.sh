#!/usr/bin/env bash
# The Slurm route of `foresight sweep` (issue 11), for real: brings up a one-node Slurm cluster
# on localhost (munge + slurmctld + slurmd, configuration written here into a scratch folder,
# proctrack/linuxproc, no cgroups), emits a 2 x 2 sweep, submits its array with sbatch, waits for
# it, and collects. Exits 77 (ctest's skip code) with a clear message where the daemons cannot
# start (no Slurm or munge installed, not root).
#   slurm_test.sh FORESIGHT SOURCE_DIR DATA_ROOT SCRATCH
set -uo pipefail
foresight=$1 source_dir=$2 data=$3 scratch=$4
skip() { echo "SKIP: $*"; exit 77; }
for tool in munged slurmctld slurmd sbatch sinfo; do
  command -v "$tool" >/dev/null || skip "$tool not found (apt-get install slurm-wlm munge)"
done
[ "$(id -u)" = 0 ] || skip "the one-node cluster runs its daemons as root; run as root"

rm -rf "$scratch" && mkdir -p "$scratch"/{state,spool,log}
t=$scratch
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  wait 2>/dev/null
}
trap cleanup EXIT

# munge with its own key and socket, so a system munge (if any) is left alone.
dd if=/dev/urandom of="$t/munge.key" bs=1024 count=1 status=none && chmod 400 "$t/munge.key"
munged --foreground --force --key-file="$t/munge.key" --socket="$t/munge.sock" \
  --pid-file="$t/munged.pid" --log-file="$t/log/munged.log" --seed-file="$t/munged.seed" \
  2>> "$t/log/munged.log" &
pids+=($!)
for _ in $(seq 50); do [ -S "$t/munge.sock" ] && break; sleep 0.1; done
[ -S "$t/munge.sock" ] || skip "munged did not start: $(tail -3 "$t/log/munged.log" 2>/dev/null)"

# Ports away from the defaults, in case a real cluster runs here.
cat > "$t/slurm.conf" <<CONF
ClusterName=foresight-test
SlurmctldHost=localhost
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
AuthInfo=socket=$t/munge.sock
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$t/state
SlurmdSpoolDir=$t/spool
SlurmctldPidFile=$t/slurmctld.pid
SlurmdPidFile=$t/slurmd.pid
SlurmctldLogFile=$t/log/slurmctld.log
SlurmdLogFile=$t/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$t/slurm.conf
slurmctld -D -i > "$t/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N localhost > "$t/log/slurmd.out" 2>&1 &
pids+=($!)
up=
for _ in $(seq 100); do
  if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then up=1; break; fi
  sleep 0.2
done
[ -n "$up" ] || skip "slurmd did not come up: $(tail -3 "$t/log/slurmctld.log" "$t/log/slurmd.log" 2>/dev/null)"
echo "slurm: one node up ($(sinfo -h -o '%P %T %c CPUs'))"

# Two scenarios (smoke and a copy with the person further away) x two controllers, no predictor.
mkdir -p "$t/scenarios"
cp "$source_dir/scenarios/smoke.yaml" "$t/scenarios/near.yaml"
sed 's/position: \[1.0, 0.0, 0.0\]/position: [1.4, 0.0, 0.0]/' "$source_dir/scenarios/smoke.yaml" > "$t/scenarios/far.yaml"
"$foresight" sweep "$t/scenarios" --controllers none,reactive --no-predictor --data "$data" \
  --emit "$t/sweep" || { echo "FAIL: sweep --emit"; exit 1; }
[ "$(wc -l < "$t/sweep/jobs.txt")" = 4 ] || { echo "FAIL: jobs.txt has not 4 lines"; exit 1; }
(cd "$t" && sbatch --wait --parsable "$t/sweep/sweep.sbatch") > "$t/sbatch.out" 2>&1
rc=$?
echo "sbatch: $(cat "$t/sbatch.out") (exit $rc)"
[ $rc = 0 ] || { echo "FAIL: the array failed"; tail -5 "$t/log/slurmd.log"; exit 1; }
"$foresight" sweep --collect "$t/sweep" --no-plots || { echo "FAIL: collect"; exit 1; }
grep -q "Runs: 4 complete of 4" "$t/sweep/sweep.md" || { echo "FAIL: not 4 complete"; exit 1; }
echo "slurm_test: a 4-run array ran on the one-node cluster and was collected"
