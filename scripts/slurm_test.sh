#!/usr/bin/env bash
# Tests scripts/slurm_sweep.sh on a real one-node Slurm: starts munge, slurmctld and slurmd on
# this host (config and state in a temporary folder), submits a two-dof sweep (5 levels, each
# method) as 4 array tasks and the merge, checks the merged file is byte-identical to the same
# sweep run in one process, then deletes one shard's output, submits again and checks that only
# that shard ran and the merge is whole again; last, a failing shard cancels the merge. Stops
# the daemons it started, by pid.
#
#   scripts/slurm_test.sh [PATH_TO_rapier-muscles]
#
# Needs root and Debian's slurm-wlm and munge (apt-get install slurm-wlm munge).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$(realpath "${1:-target/release/rapier-muscles}")
[ -x "$bin" ] || { echo "no binary at $bin: cargo build --release first" >&2; exit 2; }
for tool in munged slurmctld slurmd sbatch squeue; do
    command -v $tool >/dev/null || { echo "$tool not found: apt-get install slurm-wlm munge" >&2; exit 2; }
done
[ "$(id -u)" = 0 ] || { echo "run as root (the test cluster's daemons run as root)" >&2; exit 2; }

tmp=$(mktemp -d /tmp/rapier-muscles-slurm.XXXXXX)
chmod 755 "$tmp"
pids=()
stop() {
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
    for pid in "${pids[@]}"; do
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$pid" 2>/dev/null || true
    done
    rm -rf "$tmp"
}
trap stop EXIT
fail() { echo "FAIL: $*" >&2; for f in "$tmp"/*.log "$tmp"/run*/logs/*.log; do [ -f "$f" ] && { echo "--- $f" >&2; tail -5 "$f" >&2; }; done; exit 1; }

# munge: a key of its own, its socket in the temporary folder.
mkdir -p "$tmp/munge"
head -c 1024 /dev/urandom > "$tmp/munge/munge.key"
chown -R munge:munge "$tmp/munge"
chmod 711 "$tmp/munge"
chmod 400 "$tmp/munge/munge.key"
runuser -u munge -- munged --key-file="$tmp/munge/munge.key" --socket="$tmp/munge/munge.socket" \
    --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/munge/munged.log" \
    --seed-file="$tmp/munge/munged.seed"
for _ in $(seq 50); do [ -s "$tmp/munge/munged.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$tmp/munge/munged.pid")")

host=$(hostname -s)
memory=$(( $(free -m | awk '/^Mem:/ {print $2}') / 2 ))
mkdir -p "$tmp/state" "$tmp/spool"
export SLURM_CONF=$tmp/slurm.conf
cat > "$SLURM_CONF" <<EOF
ClusterName=rapiermuscles
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
CredType=cred/munge
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$(nproc) RealMemory=$memory State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -f "$SLURM_CONF"
for _ in $(seq 50); do [ -s "$tmp/slurmctld.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$tmp/slurmctld.pid")")
slurmd -f "$SLURM_CONF"
for _ in $(seq 50); do [ -s "$tmp/slurmd.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$tmp/slurmd.pid")")
for _ in $(seq 100); do sinfo -h -o %t 2>/dev/null | grep -qx idle && break; sleep 0.2; done
sinfo -h -o %t | grep -qx idle || fail "the test node did not come up"

# wait_for IDS: until none of the jobs is queued or running (at most 120 s).
wait_for() {
    for _ in $(seq 600); do
        [ -z "$(squeue -h -j "$1" 2>/dev/null)" ] && return 0
        sleep 0.2
    done
    fail "jobs $1 still running after 120 s"
}
# submit DIR ARGS...: the sweep as 4 shards and a merge, waited for.
submit() {
    local dir=$1
    shift
    local printed ids
    printed=$(scripts/slurm_sweep.sh --shards 4 --out "$dir" --bin "$bin" -- "$@")
    ids=$(echo "$printed" | sed -n 's/.*squeue -j \([0-9,]*\).*/\1/p')
    [ -n "$ids" ] || fail "no job ids in: $printed"
    wait_for "$ids"
}

for method in static simulate; do
    run=$tmp/run-$method
    args=(--arm two-dof --levels 5 --method "$method")
    "$bin" sweep "${args[@]}" --out "$tmp/single-$method" >/dev/null
    submit "$run" "${args[@]}"
    cmp "$run/sweep.csv" "$tmp/single-$method/sweep.csv" || fail "$method: merged file differs"
    # A lost shard: the resubmitted array runs only that one, and the merge is whole again.
    rm "$run/shards/sweep-shard-3-of-4.csv" "$run/sweep.csv"
    submit "$run" "${args[@]}"
    cmp "$run/sweep.csv" "$tmp/single-$method/sweep.csv" || fail "$method: resumed merge differs"
    left_alone=$(grep -l "already complete" "$run"/logs/shard-*.log | wc -l)
    [ "$left_alone" = 3 ] || fail "$method: $left_alone shards left alone on resubmission, not 3"
    grep -q "already complete" "$run/logs/shard-3.log" && fail "$method: shard 3 was not run again"
    echo "slurm $method: 4 shards + merge identical to one process; resubmission ran only shard 3"
done
# A failing shard (its folder holds shard 2 of another sweep) cancels the merge; merging by hand
# names the foreign shard.
run=$tmp/run-static
cp "$tmp/run-simulate/shards/sweep-shard-2-of-4.json" "$run/shards/"
rm "$run/sweep.csv"
submit "$run" --arm two-dof --levels 5 --method static
[ -e "$run/sweep.csv" ] && fail "the merge ran after a shard failed"
grep -q "different sweep" "$run/logs/shard-2.log" || fail "shard 2's log does not say why it failed"
message=$("$bin" merge "$run/shards" --out "$run" 2>&1) && fail "merging a foreign shard succeeded"
echo "$message" | grep -q "sweep-shard-2-of-4" || fail "the merge error does not name shard 2: $message"
echo "slurm: a failed shard cancels the merge, and merge names it"
echo "slurm test OK"
