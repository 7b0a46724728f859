#!/bin/bash
# Submits a drifter study to Slurm as an array of N shards and a merge that runs after all of
# them succeeded. Run it from the repository root, after `make build`:
#
#   analysis/slurm/submit.sh analysis/studies/repro-sensitivity.toml results/studies 16
#
# Prints the array's and the merge's job ids. Extra sbatch options (partition, account, time
# limit) can be given in SBATCH_OPTS, e.g. SBATCH_OPTS="--partition=short --time=00:30:00";
# SBATCH_OPTS is split on spaces (deliberately unquoted), so an option value cannot contain one.
set -euo pipefail
study=${1:?usage: submit.sh STUDY.toml OUT_DIR N}
out=${2:?usage: submit.sh STUDY.toml OUT_DIR N}
n=${3:?usage: submit.sh STUDY.toml OUT_DIR N}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out/logs"
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_OPTS:-} --array=1-"$n" --chdir="$PWD" \
    --output="$out/logs/shard-%A_%a.out" "$here/study-array.sbatch" "$study" "$out" "$n")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_OPTS:-} --dependency=afterok:"$array" --chdir="$PWD" \
    --output="$out/logs/merge-%j.out" "$here/study-merge.sbatch" "$study" "$out" "$n")
merge=${merge%%;*}
echo "array job $array ($n shards), merge job $merge"
