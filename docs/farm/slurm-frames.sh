#!/bin/bash
# A frame range as a Slurm job array: each array task renders FRAMES_PER_TASK frames
# (the task id picks them), skipping frames that exist, so a requeued task resumes.
#
#   sbatch --array=0-23 docs/farm/slurm-frames.sh scene.toml 'out/frame_####.png'
#
# Frames are numbered from 1; task t renders frames t*K+1 .. t*K+K (K = FRAMES_PER_TASK,
# default 1). Exit codes: machband's 2 (bad input) fails the task for good; 1 may be
# retried (sbatch --requeue, or the farm's own retry).
#SBATCH --job-name=machband-frames
#SBATCH --cpus-per-task=2
#SBATCH --output=machband-frames-%A_%a.log
set -euo pipefail
scene=$1
out=$2
k=${FRAMES_PER_TASK:-1}
first=$((SLURM_ARRAY_TASK_ID * k + 1))
last=$((first + k - 1))
exec "${MACHBAND:-machband}" render "$scene" --frames "$first-$last" --skip-existing \
    --threads "${SLURM_CPUS_PER_TASK:-0}" --progress always -o "$out"
