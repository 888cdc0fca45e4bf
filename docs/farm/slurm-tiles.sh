#!/bin/bash
# One tile of a large still per array task: task I renders --tile I/N.
#
#   sbatch --array=0-15 docs/farm/slurm-tiles.sh scene.toml 16 tiles/big
#
# writes tiles/big.I.exr (the extension of $4, default exr); stitch them with
# slurm-stitch.sh, submitted to run after every task succeeded (slurm-still.sh does both).
#SBATCH --job-name=machband-tiles
#SBATCH --cpus-per-task=2
#SBATCH --output=machband-tiles-%A_%a.log
set -euo pipefail
scene=$1
n=$2
prefix=$3
ext=${4:-exr}
i=$SLURM_ARRAY_TASK_ID
exec "${MACHBAND:-machband}" render "$scene" --tile "$i/$n" \
    --threads "${SLURM_CPUS_PER_TASK:-0}" --progress always -o "$prefix.$i.$ext"
