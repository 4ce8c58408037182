#!/usr/bin/env bash
# Submits a sweep to Slurm as a job array of N shards plus a merge job that runs once every shard
# succeeded (--dependency=afterok). Prints the job ids and where the merged file will be.
#
#   scripts/slurm_sweep.sh --shards N --out DIR [--threads T] [--bin PATH] -- SWEEP_ARGS...
#
# SWEEP_ARGS are `rapier-muscles sweep`'s (arm, grid or samples, method), e.g.
#   scripts/slurm_sweep.sh --shards 16 --out /scratch/me/sweep -- --arm two-dof --levels 21 --method static
# Shards write DIR/shards/sweep-shard-I-of-N.{csv,json}; the merge writes DIR/sweep.{csv,json}.
# Shards run with --resume: submitting the same sweep again runs only the shards that are
# missing or incomplete, then the merge. If a shard fails, the merge is cancelled: its log
# (DIR/logs/shard-I.log) says why. Extra sbatch options go in SBATCH_OPTIONS (e.g.
# "--partition=short --time=2:00:00").
set -euo pipefail

shards="" out="" threads=1 bin="rapier-muscles"
while [ $# -gt 0 ]; do
    case $1 in
    --shards) shards=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --bin) bin=$2; shift 2 ;;
    --) shift; break ;;
    *) echo "unknown option $1 (see the header of $0)" >&2; exit 2 ;;
    esac
done
if ! [[ $shards =~ ^[1-9][0-9]*$ ]] || [ -z "$out" ] || [ $# -eq 0 ]; then
    echo "usage: $0 --shards N --out DIR [--threads T] [--bin PATH] -- SWEEP_ARGS..." >&2
    exit 2
fi
command -v sbatch >/dev/null || { echo "sbatch not found: run this on a Slurm login node" >&2; exit 2; }
bin=$(command -v "$bin" || true)
[ -x "$bin" ] || { echo "the rapier-muscles binary was not found: give --bin PATH" >&2; exit 2; }
mkdir -p "$out/shards" "$out/logs"
out=$(cd "$out" && pwd)
args=$(printf ' %q' "$@")

# shellcheck disable=SC2086 # SBATCH_OPTIONS is a list of options
array=$(sbatch --parsable ${SBATCH_OPTIONS:-} --job-name=sweep-shards --array=1-"$shards" \
    --cpus-per-task="$threads" --output="$out/logs/shard-%a.log" \
    --wrap="$(printf '%q' "$bin") sweep$args --threads $threads --shard \$SLURM_ARRAY_TASK_ID/$shards --resume --out $(printf '%q' "$out/shards")")
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_OPTIONS:-} --job-name=sweep-merge --dependency=afterok:"$array" \
    --kill-on-invalid-dep=yes \
    --output="$out/logs/merge.log" \
    --wrap="$(printf '%q' "$bin") merge $(printf '%q' "$out/shards") --out $(printf '%q' "$out")")
echo "shards: job array $array ($shards tasks), logs in $out/logs"
echo "merge:  job $merge, after every shard succeeded (cancelled if one fails: see its log, fix, submit again)"
echo "result: $out/sweep.csv (and sweep.json); watch with: squeue -j $array,$merge"
