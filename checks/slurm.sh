#!/usr/bin/env bash
# A real distributed sweep: a one-node Slurm from Debian's packages runs the
# job script of docs/sweeps.md (extracted from the page, as it stands) as a
# 3-task array over a small sweep; the merged shards must equal the
# unsharded run byte for byte (results and summary).
#
# Needs root (apt-get, munged and slurmd as root) and no systemd: the
# daemons run in the foreground in the background of this script, each
# stopped by its process id on exit. FLATLOOPS_BIN names the binary
# (default: the release build, built if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
start_s=$(date +%s)

if [ "$(id -u)" != 0 ]; then
  echo "slurm check: needs root (apt-get, munged, slurmd); not run" >&2
  exit 1
fi

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

bin=${FLATLOOPS_BIN:-${CARGO_TARGET_DIR:-target}/release/flatloops}
if [ ! -x "$bin" ]; then
  cargo build --release -p flatloops-cli
fi
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")

work=$(mktemp -d /tmp/flatloops-slurm.XXXXXX)
pids=()
stop_daemons() {
  for pid in "${pids[@]}"; do
    kill "$pid" 2>/dev/null || true
  done
  for pid in "${pids[@]}"; do
    wait "$pid" 2>/dev/null || true
  done
}
on_exit() {
  status=$?
  stop_daemons
  if [ "$status" != 0 ]; then
    for log in "$work"/*.log; do
      [ -f "$log" ] && { echo "--- $log"; tail -n 30 "$log"; } >&2
    done
  fi
  rm -rf "$work"
  exit "$status"
}
trap on_exit EXIT

# munge: its own key, socket and files under $work.
mkdir -p "$work/munge"
chmod 700 "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged --foreground --force \
  --key-file="$work/munge/munge.key" \
  --socket="$work/munge/munge.socket" \
  --pid-file="$work/munge/munged.pid" \
  --seed-file="$work/munge/munged.seed" \
  --log-file="$work/munged.log" 2>>"$work/munged.log" &
pids+=($!)

host=$(hostname -s)
cpus=$(nproc)
port=${FLATLOOPS_SLURM_PORT:-16817}
mkdir -p "$work/state" "$work/spool"
cat >"$work/slurm.conf" <<EOF
ClusterName=flatloops-check
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
MailProg=/bin/true
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=check Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$work/slurm.conf

for _ in $(seq 50); do
  [ -S "$work/munge/munge.socket" ] && break
  sleep 0.1
done
slurmctld -D -f "$SLURM_CONF" 2>>"$work/slurmctld.log" &
pids+=($!)
slurmd -D -f "$SLURM_CONF" 2>>"$work/slurmd.log" &
pids+=($!)

ready=
for _ in $(seq 60); do
  if sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then
    ready=1
    break
  fi
  sleep 1
done
[ -n "$ready" ] || { echo "slurm check: the node did not come up" >&2; exit 1; }

# The job script of docs/sweeps.md, as it stands.
awk '/<!-- slurm-job:/ { found = 1; next }
     found && /^```bash$/ { inside = 1; next }
     inside && /^```$/ { exit }
     inside { print }' docs/sweeps.md >"$work/job.sh"
grep -q 'flatloops sweep' "$work/job.sh" || { echo "slurm check: no job script in docs/sweeps.md" >&2; exit 1; }

# A small sweep: 6 runs of 1 s.
mkdir -p "$work/sweep"
cat >"$work/sweep/small.toml" <<'EOF'
seed = 7
[fixed]
duration = 1.0
[grid.parameters]
mass = [-10.0, 0.0, 10.0]
wind_speed = [0.0, 2.0]
EOF

cd "$work/sweep"
export PATH="$(dirname "$bin"):$PATH"
job=$(sbatch --parsable --array=1-3 --cpus-per-task=1 \
  --output="$work/task-%a.log" "$work/job.sh" small.toml out 3)
echo "submitted array job $job"
for _ in $(seq 300); do
  [ -z "$(squeue -h -j "$job" 2>/dev/null)" ] && break
  sleep 1
done
[ -z "$(squeue -h -j "$job" 2>/dev/null)" ] || { echo "slurm check: job $job still queued" >&2; exit 1; }
for k in 1 2 3; do
  test -s "out/r-$k/results.jsonl" || { echo "slurm check: task $k wrote no results" >&2; cat "$work/task-$k.log" >&2 || true; exit 1; }
done

flatloops merge out/all/results.jsonl out/r-*/results.jsonl
flatloops sweep small.toml --out out/all >/dev/null
flatloops sweep small.toml --out whole --threads 1 >/dev/null
flatloops merge whole/sorted.jsonl whole/results.jsonl >/dev/null
cmp out/all/results.jsonl whole/sorted.jsonl
cmp out/all/summary.md whole/summary.md
test "$(wc -l <out/all/results.jsonl)" = 6

cd "$repo"
echo "slurm check: 3 array tasks merged equal the unsharded sweep ($(($(date +%s) - start_s)) s)"
