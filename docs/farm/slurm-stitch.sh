#!/bin/bash
# Puts the tiles of slurm-tiles.sh together (after the array: --dependency=afterok).
#
#   sbatch --dependency=afterok:$ARRAY_JOB docs/farm/slurm-stitch.sh 16 tiles/big big.exr
#SBATCH --job-name=machband-stitch
#SBATCH --output=machband-stitch-%j.log
set -euo pipefail
n=$1
prefix=$2
out=$3
ext=${out##*.}
tiles=()
for ((i = 0; i < n; i++)); do tiles+=("$prefix.$i.$ext"); done
exec "${MACHBAND:-machband}" stitch -o "$out" "${tiles[@]}"
