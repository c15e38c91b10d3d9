#!/usr/bin/env bash
# One shard of a sharded tempera render or reference, as one task of a
# Slurm job array: task I of an array of N runs `--shard I/N`.
#
#   sbatch --array=0-3 --cpus-per-task=2 \
#       --export=ALL,TEMPERA_SHARDS=4,TEMPERA_PARTS=$PWD/parts \
#       deploy/slurm/shard.sbatch render paper --mutations-per-pixel 256 --threads 8
#
# The arguments are tempera's (a `render` or `reference` command line
# without --shard and -o): the same for every task. For a render, --threads
# is that of the whole render (the shards split it), so give N times
# --cpus-per-task. The part goes to $TEMPERA_PARTS/part-I.part, a directory
# every node sees. A re-run task replaces its render part (or extends its
# reference part); Slurm's SIGTERM before a time limit or preemption makes
# tempera write what it has, marked interrupted, and exit 130, so the
# dependent merge (afterok) does not run on it.
#SBATCH --job-name=tempera-shard
#SBATCH --ntasks=1
#SBATCH --output=tempera-shard-%A_%a.out
set -euo pipefail

: "${SLURM_ARRAY_TASK_ID:?submit this script as a job array: sbatch --array=0-(N-1)}"
shards="${TEMPERA_SHARDS:-${SLURM_ARRAY_TASK_COUNT:?set TEMPERA_SHARDS to the number of shards}}"
parts="${TEMPERA_PARTS:?set TEMPERA_PARTS to a directory every node sees}"
tempera="${TEMPERA:-tempera}"
[ "$#" -gt 0 ] || { echo "usage: sbatch --array=0-(N-1) $0 render|reference ARGS..." >&2; exit 2; }

mkdir -p "$parts"
# exec: Slurm's signals reach tempera itself, not a waiting shell.
exec "$tempera" "$@" --shard "$SLURM_ARRAY_TASK_ID/$shards" \
    -o "$parts/part-$SLURM_ARRAY_TASK_ID.part"
