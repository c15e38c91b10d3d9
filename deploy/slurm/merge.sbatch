#!/usr/bin/env bash
# Merges the parts of a sharded tempera run once every shard succeeded:
#
#   sbatch --dependency=afterok:ARRAY_JOB_ID \
#       --export=ALL,TEMPERA_PARTS=$PWD/parts deploy/slurm/merge.sbatch out.exr [--png out.png]
#
# The arguments are `tempera merge`'s besides the parts: the output first.
# Render parts give the image (the single run's, byte for byte, for a
# sample or mutation budget); reference parts give a reference with its
# .film and .toml.
#SBATCH --job-name=tempera-merge
#SBATCH --ntasks=1
#SBATCH --output=tempera-merge-%j.out
set -euo pipefail

parts="${TEMPERA_PARTS:?set TEMPERA_PARTS to the directory of the parts}"
tempera="${TEMPERA:-tempera}"
[ "$#" -gt 0 ] || { echo "usage: sbatch --dependency=afterok:JOB $0 OUT.exr [merge options]" >&2; exit 2; }
out="$1"
shift
exec "$tempera" merge -o "$out" "$@" "$parts"/part-*.part
