#!/bin/bash
# `make slurm-check`: runs a small drifter study on a real single-node Slurm cluster on this
# machine and checks that the merged result is byte for byte the unsharded one.
#
#   1. installs Debian's slurmctld, slurmd, slurm-client and munge if they are missing (root);
#   2. starts munged and, from a throw-away configuration in a temporary folder, slurmctld and
#      slurmd listening on loopback only;
#   3. submits the study as an array of N shards plus a merge job that depends on it
#      (analysis/slurm/submit.sh), and waits for the merge;
#   4. runs the same study unsharded with `drifter study run` and compares CSV and Parquet;
#   5. stops the daemons it started and removes the folder (also on failure).
#
# Cleanup touches only what this script started: the two jobs it submitted (by their ids, and
# only once its own throw-away configuration is in place, so a SLURM_CONF that points at a real
# cluster is never used to cancel anything), and the daemons it started (by their pid files).
# The daemons run as the invoking user (SlurmUser and SlurmdUser root: CI runs as root).
#
# Usage: analysis/slurm/check.sh [STUDY.toml] [N]   (default: analysis/studies/slurm-check.toml, 4)
# Expects target/debug/drifter to be built (`make build`). Environment, for long studies (the
# joint search of `make repro-search-slurm`):
#   SLURM_CHECK_TIMEOUT_S  how long to wait for the merge job (default 600 s)
#   SLURM_CHECK_LOCAL      a folder that already holds the unsharded run's NAME.csv and
#                          NAME.parquet; compared against instead of running the study again
#   SLURM_CHECK_KEEP       a folder to copy the merged table (CSV, Parquet) and the shard logs into
#   SLURM_CHECK_TASKS      run only these array tasks (e.g. 1-2 of N), without a merge, and
#                          compare each shard's rows with the same members' rows of the table in
#                          SLURM_CHECK_LOCAL (a part of a long study, timed)
#   DRIFTER                the drifter binary (default target/debug/drifter)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
study=${1:-$root/analysis/studies/slurm-check.toml}
n=${2:-4}
drifter=${DRIFTER:-$root/target/debug/drifter}
timeout_s=${SLURM_CHECK_TIMEOUT_S:-600}
[ -x "$drifter" ] || { echo "slurm-check: $drifter missing; run make build first" >&2; exit 1; }
start=$(date +%s.%N)

need=()
for cmd in slurmctld slurmd sbatch munged; do command -v "$cmd" >/dev/null || need+=("$cmd"); done
if [ ${#need[@]} -gt 0 ]; then
    [ "$(id -u)" = 0 ] || { echo "slurm-check: missing ${need[*]}; install slurmctld slurmd slurm-client munge (needs root)" >&2; exit 1; }
    echo "slurm-check: installing slurmctld slurmd slurm-client munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null
fi

work=$(mktemp -d /tmp/drifter-slurm.XXXXXX)
started_munge=""
own_conf=""
job_ids=""
cleanup() {
    local rc=$?
    if [ -n "$own_conf" ] && [ -n "$job_ids" ]; then
        # shellcheck disable=SC2086
        SLURM_CONF="$own_conf" scancel --quiet $job_ids 2>/dev/null || true
    fi
    for pidfile in "$work/slurmd.pid" "$work/slurmctld.pid"; do
        [ -f "$pidfile" ] && kill "$(cat "$pidfile")" 2>/dev/null || true
    done
    [ -n "$started_munge" ] && kill "$started_munge" 2>/dev/null || true
    sleep 1
    if [ $rc -ne 0 ]; then
        echo "slurm-check: FAILED; daemon logs follow" >&2
        tail -n 20 "$work"/*.log >&2 2>/dev/null || true
    fi
    rm -rf "$work"
    exit $rc
}
trap cleanup EXIT

# munge: a throw-away key and socket of our own, so that a system munged is not touched.
mkdir -p "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 700 "$work/munge"; chmod 400 "$work/munge/munge.key"
munged --force --key-file="$work/munge/munge.key" --socket="$work/munge/munge.socket" \
    --pid-file="$work/munge/munged.pid" --log-file="$work/munged.log" \
    --seed-file="$work/munge/munged.seed"
for _ in $(seq 50); do [ -f "$work/munge/munged.pid" ] && break; sleep 0.1; done
started_munge=$(cat "$work/munge/munged.pid")

# Two free loopback ports for slurmctld and slurmd.
ports=$(python3 -c 'import socket
s=[socket.socket() for _ in range(2)]
[x.bind(("127.0.0.1",0)) for x in s]
print(" ".join(str(x.getsockname()[1]) for x in s))')
read -r ctld_port slurmd_port <<<"$ports"
cpus=$(nproc)
mkdir -p "$work/state" "$work/spool"
cat > "$work/slurm.conf" <<CONF
ClusterName=drifter-check
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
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
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=check Nodes=localhost Default=YES MaxTime=UNLIMITED State=UP
CONF
export SLURM_CONF=$work/slurm.conf
own_conf=$SLURM_CONF
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF" -N localhost
for _ in $(seq 100); do
    state=$(sinfo -h -n localhost -o %T 2>/dev/null || true)
    case "$state" in idle*|mix*|alloc*) break ;; esac
    sleep 0.2
done
echo "slurm-check: cluster up ($(sinfo -h -o '%P %D %T %c' | tr '\n' ' '), $(sbatch --version))"

out=$work/sharded
mkdir -p "$out"
cd "$root"
slurm_start=$(date +%s.%N)
if [ -n "${SLURM_CHECK_TASKS:-}" ]; then
    [ -n "${SLURM_CHECK_LOCAL:-}" ] || { echo "slurm-check: SLURM_CHECK_TASKS needs SLURM_CHECK_LOCAL" >&2; exit 1; }
    mkdir -p "$out/logs"
    array_id=$(DRIFTER="$drifter" sbatch --parsable --array="$SLURM_CHECK_TASKS" --chdir="$PWD" \
        --output="$out/logs/shard-%A_%a.out" analysis/slurm/study-array.sbatch "$study" "$out" "$n")
    array_id=${array_id%%;*}
    job_ids=$array_id
    echo "slurm-check: array job $array_id (tasks $SLURM_CHECK_TASKS of $n)"
    deadline=$((SECONDS + timeout_s))
    while squeue -h -j "$array_id" 2>/dev/null | grep -q .; do
        [ $SECONDS -lt $deadline ] || { echo "slurm-check: array job did not finish in $timeout_s s" >&2; exit 1; }
        sleep 0.5
    done
    slurm_s=$(python3 -c "import time; print(f'{time.time() - $slurm_start:.1f}')")
    table=$(ls "$SLURM_CHECK_LOCAL"/*.csv | head -1)
    rows=0
    for shard in "$out"/shards/*.csv; do
        k=$(sed -n 's/^# shard: \([0-9]*\)\/.*/\1/p' "$shard")
        # The shard's rows against the local table's rows of the same members (m mod N = k - 1).
        cmp <(grep -v '^#' "$shard" | tail -n +2) \
            <(grep -v '^#' "$table" | tail -n +2 | awk -F, -v n="$n" -v k="$k" '$1 % n == k - 1') \
            || { echo "slurm-check: shard $k/$n differs from $table" >&2; exit 1; }
        rows=$((rows + $(grep -v '^#' "$shard" | tail -n +2 | wc -l)))
    done
    shards=$(ls "$out"/shards | wc -l)
    [ -n "${SLURM_CHECK_KEEP:-}" ] && { mkdir -p "$SLURM_CHECK_KEEP"; cp -r "$out/logs" "$out/shards" "$SLURM_CHECK_KEEP"/; }
    echo "slurm-check: passed: $shards shards of $n run by Slurm array job $array_id equal their rows of $table byte for byte ($rows rows); Slurm $slurm_s s from submission to the last shard"
    exit 0
fi
ids=$(DRIFTER="$drifter" analysis/slurm/submit.sh "$study" "$out" "$n")
echo "slurm-check: $ids"
merge_id=${ids##* }
array_id=$(sed -n 's/^array job \([0-9]*\).*/\1/p' <<<"$ids")
job_ids="$array_id $merge_id"
deadline=$((SECONDS + timeout_s))
while squeue -h -j "$merge_id" 2>/dev/null | grep -q .; do
    [ $SECONDS -lt $deadline ] || { echo "slurm-check: merge job did not finish in $timeout_s s" >&2; exit 1; }
    sleep 0.5
done
slurm_s=$(python3 -c "import time; print(f'{time.time() - $slurm_start:.1f}')")
merge_state=$(sacct -n -X -j "$merge_id" -o State 2>/dev/null | tr -d ' ' || true)
name=$(basename "$(ls "$out"/*.csv)" .csv) || { echo "slurm-check: no merged table; logs:" >&2; cat "$out"/logs/* >&2; exit 1; }
if [ -n "${SLURM_CHECK_KEEP:-}" ]; then
    mkdir -p "$SLURM_CHECK_KEEP"
    cp "$out/$name.csv" "$out/$name.parquet" "$SLURM_CHECK_KEEP"/
    cp -r "$out/logs" "$SLURM_CHECK_KEEP"/
fi
local_dir=${SLURM_CHECK_LOCAL:-$work/local}
[ -n "${SLURM_CHECK_LOCAL:-}" ] || "$drifter" study run "$study" --out-dir "$local_dir" 2>/dev/null
cmp "$out/$name.csv" "$local_dir/$name.csv"
cmp "$out/$name.parquet" "$local_dir/$name.parquet"
rows=$(grep -vc '^#' "$out/$name.csv")
shards=$(ls "$out"/shards | wc -l)
elapsed=$(python3 -c "import time; print(f'{time.time() - $start:.1f}')")
echo "slurm-check: passed: $shards shards merged by Slurm job $merge_id${merge_state:+ ($merge_state)} equal the unsharded run byte for byte ($((rows - 1)) rows, CSV and Parquet); Slurm $slurm_s s from submission to merge, $elapsed s in all"
