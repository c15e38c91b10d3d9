#!/usr/bin/env bash
# Submits a sharded tempera render (or reference) to Slurm: a job array of
# N shards and a merge that runs when all of them have succeeded.
#
#   deploy/slurm/submit.sh N PARTS_DIR OUT.exr render paper --mutations-per-pixel 256 --threads 8
#
# Prints the two job ids (array, merge). Extra sbatch options for the
# shards (partition, --cpus-per-task, --time) go in $SHARD_SBATCH_OPTIONS,
# for the merge in $MERGE_SBATCH_OPTIONS; $TEMPERA names the binary if it
# is not on the nodes' PATH.
set -euo pipefail

[ "$#" -ge 4 ] || { sed -n '2,10p' "$0" >&2; exit 2; }
n="$1"; parts="$2"; out="$3"; shift 3
case "$n" in ''|*[!0-9]*|0) echo "N must be a positive whole number, not '$n'" >&2; exit 2 ;; esac
here="$(cd "$(dirname "$0")" && pwd)"
mkdir -p "$parts"
parts="$(cd "$parts" && pwd)"
export TEMPERA_SHARDS="$n" TEMPERA_PARTS="$parts"
# shellcheck disable=SC2086 # the option variables are lists of words
array=$(sbatch --parsable ${SHARD_SBATCH_OPTIONS:-} --array="0-$((n - 1))" \
    --export=ALL "$here/shard.sbatch" "$@")
array="${array%%;*}"
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${MERGE_SBATCH_OPTIONS:-} --dependency="afterok:$array" \
    --kill-on-invalid-dep=yes --export=ALL "$here/merge.sbatch" "$out")
echo "$array ${merge%%;*}"
