#!/usr/bin/env bash
# A campaign on a real Slurm scheduler: starts a one-node Slurm cluster on
# this machine, submits a 3-task job array (`sim sweep --shard
# $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT`, 4 short runs per shard),
# waits for it, merges, and compares the merged files byte for byte with the
# same campaign run unsharded.
#
# Usage: tools/slurm_smoke.sh [--no-install]
#   Installs Debian's slurm-wlm and munge with apt-get (needs root) unless
#   --no-install. SIM=path/to/sim picks the binary (default
#   target/release/sim, built if missing).
#
# Isolation: everything lives in a temporary folder: its own slurm.conf
# (SLURM_CONF), its own munge key and socket, ports 16817/16818 (not
# Slurm's defaults), daemons bound to 127.0.0.1 only, stopped on exit. An
# installed Slurm or munge configuration is never read or changed.
# Exit codes: 0 identical, 1 a real failure, 77 Slurm cannot start here.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD

install=1
[[ "${1:-}" == "--no-install" ]] && install=0

if (( install )); then
  if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    echo "== apt-get install slurm-wlm munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
  fi
fi
for cmd in slurmctld slurmd sbatch sinfo munged mungekey; do
  if ! command -v "$cmd" >/dev/null; then
    echo "slurm_smoke: SKIPPED: $cmd is not installed (apt-get install slurm-wlm munge)"
    exit 77
  fi
done

SIM=${SIM:-$repo/target/release/sim}
if [[ ! -x "$SIM" ]]; then
  cargo build --release -q -p sim
fi
SIM=$(readlink -f "$SIM")

work=$(mktemp -d /tmp/slurm-smoke.XXXXXX)
chmod 755 "$work"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for f in "$work"/slurmctld.pid "$work"/slurmd.pid "$work"/munge/munged.pid; do
    [[ -f "$f" ]] && kill "$(cat "$f")" 2>/dev/null || true
  done
  sleep 1
  if [[ "${KEEP_WORK:-0}" != 1 ]]; then rm -rf "$work"; fi
}
trap cleanup EXIT

cannot_start() {
  echo "slurm_smoke: SKIPPED: Slurm cannot start on this machine: $1"
  for log in "$work"/munge/munged.log "$work"/slurmctld.log "$work"/slurmd.log; do
    [[ -f "$log" ]] && { echo "--- $log"; tail -n 20 "$log"; }
  done
  exit 77
}

# munge: own key, socket and logs.
mkdir -p "$work/munge"
chown munge:munge "$work/munge" 2>/dev/null || true
chmod 755 "$work/munge"
mungekey --create --keyfile="$work/munge/munge.key" >/dev/null 2>&1 || cannot_start "mungekey failed"
chown munge:munge "$work/munge/munge.key" 2>/dev/null || true
sock="$work/munge/munge.socket"
munged_args=(--socket="$sock" --key-file="$work/munge/munge.key"
  --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log"
  --seed-file="$work/munge/munge.seed")
if id munge >/dev/null 2>&1; then
  runuser -u munge -- munged "${munged_args[@]}" || cannot_start "munged did not start"
else
  munged --force "${munged_args[@]}" || cannot_start "munged did not start"
fi
chmod 755 "$work/munge"

# Slurm: one node, this machine, loopback only.
host=$(hostname -s)
mkdir -p "$work/state" "$work/spool"
cpus=$(nproc)
cat > "$work/slurm.conf" <<EOF
ClusterName=simsmoke
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
CommunicationParameters=NoCtldInAddrAny,NoInAddrAny
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=simnode NodeHostname=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=smoke Nodes=simnode Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$work/slurm.conf"
slurmctld -c -f "$SLURM_CONF" || cannot_start "slurmctld did not start"
slurmd -N simnode -f "$SLURM_CONF" || cannot_start "slurmd did not start"
for _ in $(seq 60); do
  state=$(sinfo -h -n simnode -o %T 2>/dev/null || true)
  [[ "$state" == idle* ]] && break
  sleep 1
done
[[ "${state:-}" == idle* ]] || cannot_start "node state '${state:-none}' after 60 s"
if command -v ss >/dev/null; then
  if ss -ltn | awk '{print $4}' | grep -E ':1681[78]$' | grep -v '^127\.0\.0\.1:' >/dev/null; then
    echo "slurm_smoke: a Slurm port listens beyond loopback:"; ss -ltn | grep -E ':1681[78]'
    exit 1
  fi
  echo "Slurm listens on: $(ss -ltn | awk '{print $4}' | grep -E ':1681[78]$' | tr '\n' ' ')"
fi
echo "== one-node Slurm cluster up (node simnode, $cpus CPUs, partition smoke)"

# The campaign: 12 short runs, 3 shards of 4.
camp="$work/campaign"
mkdir -p "$camp"
cat > "$camp/w.toml" <<'EOF'
size_m = [30.0, 20.0]
cell_m = 0.25
[[hills]]
center_m = [15.0, 14.0]
semi_axes_m = [4.0, 3.0]
height_m = 1.0
EOF
cat > "$camp/s.toml" <<'EOF'
world = "w.toml"
duration_s = 3
seed = 1
[start]
x_m = 3
y_m = 10
heading_deg = 0
[camera]
width_px = 160
height_px = 120
EOF
cat > "$camp/spec.toml" <<'EOF'
scenario = "s.toml"
seeds = [1, 2]
[grid]
"start.y_m" = [8, 10, 12]
"vision.estimator" = ["paper", "perspective"]
[report]
metrics = ["distance_m", "accuracy.error_std_deg"]
EOF
cat > "$camp/array.sh" <<EOF
#!/bin/bash
#SBATCH --job-name=sim-sweep
#SBATCH --array=1-3
#SBATCH --cpus-per-task=1
#SBATCH --output=$camp/slurm-%A_%a.out
exec "$SIM" sweep "$camp/spec.toml" --out "$camp/sharded" \\
  --shard "\$SLURM_ARRAY_TASK_ID/\$SLURM_ARRAY_TASK_COUNT" --jobs 1
EOF
chmod +x "$camp/array.sh"
echo "== sbatch --array=1-3 (waiting)"
t0=$(date +%s)
sbatch --wait --parsable "$camp/array.sh" > "$camp/jobid" || {
  echo "slurm_smoke: the array job failed"; cat "$camp"/slurm-*.out 2>/dev/null; exit 1; }
echo "array job $(cat "$camp/jobid") done in $(( $(date +%s) - t0 )) s"
for f in "$camp"/slurm-*.out; do
  grep -h "shard" "$f" | head -n 1
done
"$SIM" sweep merge "$camp/sharded"
"$SIM" sweep "$camp/spec.toml" --out "$camp/whole" --jobs 2 2> "$camp/whole.log"
n=0
for f in results.csv report.md $(cd "$camp/whole" && ls plots/*.png); do
  cmp "$camp/whole/$f" "$camp/sharded/$f" || { echo "slurm_smoke: $f differs"; exit 1; }
  n=$((n + 1))
done
rows=$(( $(wc -l < "$camp/sharded/results.csv") - 1 ))
[[ $rows == 12 ]] || { echo "slurm_smoke: $rows rows, expected 12"; exit 1; }
echo "slurm_smoke: OK: 3 array tasks x 4 runs merged byte-identical to the unsharded campaign ($n files, $rows rows)"
