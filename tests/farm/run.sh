#!/bin/bash
# The farm templates of docs/farm/ for real, on this machine: installs Debian's slurm-wlm,
# munge and GNU parallel (apt, as root), starts a one-node Slurm cluster on localhost,
# renders an animation as a job array and a tiled still as an array plus a dependent
# stitch job, then the same through GNU parallel with local job slots, and checks every
# image byte for byte against a render on one machine. Prints the times of each.
#
#   tests/farm/run.sh            (builds target/release/machband if needed)
#
# Exit 0 when every image matches; anything else fails the script.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
m=${MACHBAND:-$root/target/release/machband}
[ -x "$m" ] || (cd "$root" && cargo build --release --locked)
export MACHBAND=$m
farm=$root/docs/farm
work=$(mktemp -d /tmp/machband-farm.XXXXXX)
cd "$work"
log() { echo "farm: $*"; }
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f s", b - a }'; }

need=()
command -v sbatch > /dev/null || need+=(slurm-wlm)
command -v munged > /dev/null || need+=(munge)
command -v parallel > /dev/null || need+=(parallel)
if [ ${#need[@]} -gt 0 ]; then
    log "installing ${need[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}" > apt.log
fi

# The scenes: the turntable animation (24 frames, small), and a tiled still.
sed -e 's/^width = 320/width = 160/' -e 's/^height = 240/height = 120/' \
    "$root/assets/scenes/animation/turntable.toml" > anim.toml
# The still's size and samples are in its file, so every tile task reads the same scene.
sed -e 's/^width = .*/width = 640/' -e 's/^height = .*/height = 480/' \
    -e 's/^\[output\]/[output]\nsamples = 16/' "$root/tests/scenes/shadows.toml" > still.toml

log "one machine: 24 frames, and the still whole"
mkdir -p one
t=$(now); "$m" render anim.toml --frames 1-24 -o one/f_##.png > /dev/null
log "  frames 1-24: $(since "$t")"
t=$(now); "$m" render still.toml -o one/still.exr > /dev/null
log "  still (640x480, 16 samples): $(since "$t")"

check() { # check DIR: every image of one/ is in DIR with the same bytes
    local n=0 f
    for f in one/f_*.png; do
        cmp "$f" "$1/$(basename "$f")"
        n=$((n + 1))
    done
    cmp one/still.exr "$1/still.exr"
    log "  $1: $n frames and the stitched still byte-identical to one/"
}

# --- Slurm ------------------------------------------------------------------------------
host=$(hostname -s)
mkdir -p slurm/spool/ctld slurm/spool/d slurm/log
cat > slurm/slurm.conf << CONF
ClusterName=machband
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/slurm/spool/ctld
SlurmdSpoolDir=$work/slurm/spool/d
SlurmctldPidFile=$work/slurm/ctld.pid
SlurmdPidFile=$work/slurm/d.pid
SlurmctldLogFile=$work/slurm/log/ctld.log
SlurmdLogFile=$work/slurm/log/d.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=farm Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm/slurm.conf

mkdir -p slurm/munge
[ -f /etc/munge/munge.key ] || { mungekey --create --keyfile=/etc/munge/munge.key 2> /dev/null \
    || dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 2> /dev/null; }
chmod 400 /etc/munge/munge.key
mkdir -p /run/munge /var/log/munge /var/lib/munge
munged --force --socket="$work/slurm/munge/sock" --pid-file="$work/slurm/munge/pid" \
    --log-file="$work/slurm/munge/log" --seed-file="$work/slurm/munge/seed"
echo "AuthInfo=socket=$work/slurm/munge/sock" >> slurm/slurm.conf
stop() {
    for p in slurm/d.pid slurm/ctld.pid slurm/munge/pid; do
        [ -f "$work/$p" ] && kill "$(cat "$work/$p")" 2> /dev/null || true
    done
}
trap stop EXIT
slurmctld
slurmd
for _ in $(seq 60); do
    sinfo -h -o %T 2> /dev/null | grep -q idle && break
    sleep 1
done
log "slurm: $(sinfo -h -o '%P %D node %N %T %c cpus')"
mkdir -p slurm-out

t=$(now)
sbatch --wait --parsable -c 1 --array=0-23 --chdir="$work" --output="$work/slurm/log/frames-%a.log" \
    "$farm/slurm-frames.sh" anim.toml 'slurm-out/f_##.png' > slurm/frames.job
log "  sbatch --array=0-23 slurm-frames.sh (job $(cat slurm/frames.job)): $(since "$t")"
log "  task 7's log: $(tail -n 2 "$work/slurm/log/frames-7.log" | tr '\n' '|')"

t=$(now)
array=$(sbatch --parsable -c 1 --array=0-7 --chdir="$work" --output="$work/slurm/log/tile-%a.log" \
    "$farm/slurm-tiles.sh" still.toml 8 slurm-out/still.tile exr)
stitch=$(sbatch --parsable --dependency="afterok:$array" --chdir="$work" \
    --output="$work/slurm/log/stitch.log" "$farm/slurm-stitch.sh" 8 slurm-out/still.tile slurm-out/still.exr)
log "  sbatch --array=0-7 slurm-tiles.sh (job $array), then --dependency=afterok:$array slurm-stitch.sh (job $stitch)"
while squeue -h -j "$array,$stitch" 2> /dev/null | grep -q .; do sleep 1; done
log "  tiles and stitch: $(since "$t"); stitch log: $(cat "$work/slurm/log/stitch.log")"
check slurm-out
stop
trap - EXIT

# --- GNU parallel -----------------------------------------------------------------------
mkdir -p parallel-out
t=$(now)
HOSTS=: JOBS=2 "$farm/parallel.sh" frames anim.toml 1-24 'parallel-out/f_##.png' > /dev/null
log "parallel: 24 frames on 2 local slots: $(since "$t")"
t=$(now)
HOSTS=: JOBS=2 "$farm/parallel.sh" tiles still.toml 8 parallel-out/still.exr > /dev/null
log "parallel: still in 8 tiles on 2 local slots, and the stitch: $(since "$t")"
check parallel-out
rm -rf "$work"
log "all images byte-identical"
