#!/usr/bin/env bash
# CI: the Slurm path for real. Installs Debian's slurm-wlm and munge, starts
# a one-node cluster on this host without systemd (munged as the munge
# user, slurmctld, slurmd; every file under one scratch directory), submits
# deploy/slurm/submit.sh's job array of shards with its dependent merge,
# waits for them, checks that the merged image is the single run's byte for
# byte, and stops the daemons it started. Needs root (apt-get, the daemons)
# and a release build of tempera (target/release/tempera).
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"
tempera="$root/target/release/tempera"
[ -x "$tempera" ] || cargo build --release -p tempera
SHARDS=3

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    packages=(slurm-wlm munge)
    apt-get install -y -qq --no-install-recommends "${packages[@]}" >/dev/null 2>&1 ||
        { apt-get update -qq && apt-get install -y -qq --no-install-recommends "${packages[@]}" >/dev/null; }
fi

work="$(mktemp -d /tmp/tempera-slurm.XXXXXX)"
chmod 755 "$work"
pids=()
stop() {
    # Newest first: slurmd, slurmctld, then munged, which they use.
    for pidfile in "${pids[@]}"; do
        [ -s "$pidfile" ] || continue
        pid="$(cat "$pidfile")"
        kill "$pid" 2>/dev/null || continue
        for _ in $(seq 50); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.2
        done
    done
}
trap stop EXIT

# munge: a fresh key, the daemon as its own user, its socket in our directory.
install -d -o munge -g munge -m 700 "$work/munge"
install -d -o munge -g munge -m 755 "$work/munge-run"
runuser -u munge -- mungekey --create --keyfile="$work/munge/munge.key"
runuser -u munge -- munged \
    --key-file="$work/munge/munge.key" \
    --socket="$work/munge-run/munge.socket" \
    --pid-file="$work/munge-run/munged.pid" \
    --log-file="$work/munge/munged.log" \
    --seed-file="$work/munge/munged.seed"
pids=("$work/munge-run/munged.pid")

host="$(hostname -s)"
cpus="$(nproc)"
mkdir -p "$work/state" "$work/spool" "$work/jobs"
export SLURM_CONF="$work/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=tempera-ci
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge-run/munge.socket
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
# Our own state, not a previous run's (-c), daemons in the background.
slurmctld -c -f "$SLURM_CONF"
pids=("$work/slurmctld.pid" "${pids[@]}")
slurmd -f "$SLURM_CONF"
pids=("$work/slurmd.pid" "${pids[@]}")
for _ in $(seq 60); do
    sinfo -h -N -o '%T' 2>/dev/null | grep -q idle && break
    sleep 0.5
done
sinfo -N -o '%N %C %T'

# The render: the paper's scene, the paper's method, split into $SHARDS
# shards of one lane each; the single run on as many threads is the same
# image.
args=(render paper --method remlt --resolution 48x48 --mutations-per-pixel 16
      --chains 12 --bootstrap 20000 --seed 3 --threads "$SHARDS")
start=$SECONDS
export TEMPERA="$tempera"
read -r array merge < <(SHARD_SBATCH_OPTIONS="--chdir=$work/jobs --cpus-per-task=1" \
    MERGE_SBATCH_OPTIONS="--chdir=$work/jobs" \
    deploy/slurm/submit.sh "$SHARDS" "$work/parts" "$work/merged.exr" "${args[@]}")
echo "submitted job array $array (shards 0-$((SHARDS - 1))) and merge job $merge (afterok:$array)"
for _ in $(seq 600); do
    [ -z "$(squeue -h -j "$array,$merge" -o %i 2>/dev/null)" ] && break
    sleep 0.5
done
squeue -h -j "$array,$merge" -o %i | grep -q . && { echo "jobs still queued after 5 minutes" >&2; squeue >&2; exit 1; }
echo "array and merge finished in $((SECONDS - start)) s"
# Each job's first and last lines (what it ran, what it wrote): the
# acceptance tables between them are the render's, not this check's.
for out in "$work"/jobs/*.out; do
    echo "--- $(basename "$out")"
    head -n 1 "$out"
    tail -n 1 "$out"
done
ran=$(find "$work/parts" -name 'part-*.part' | wc -l)
[ "$ran" -eq "$SHARDS" ] || { echo "expected $SHARDS parts, found $ran" >&2; exit 1; }
[ -s "$work/merged.exr" ] || { echo "the merge job wrote no image" >&2; tail -n 30 "$work/slurmctld.log" >&2; exit 1; }

"$tempera" "${args[@]}" -o "$work/single.exr" 2>/dev/null
cmp "$work/single.exr" "$work/merged.exr"
echo "the merged image of $SHARDS Slurm shards is the single run's, byte for byte"
trap - EXIT
stop
rm -rf "$work"
