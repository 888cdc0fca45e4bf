#!/bin/bash
# Submits a tiled still: an array of N tile tasks, then the stitch once all succeeded.
#
#   docs/farm/slurm-still.sh scene.toml 16 big.exr
set -euo pipefail
here=$(dirname "$0")
scene=$1
n=$2
out=$3
ext=${out##*.}
prefix="${out%.*}.tile"
array=$(sbatch --parsable --array="0-$((n - 1))" "$here/slurm-tiles.sh" "$scene" "$n" "$prefix" "$ext")
stitch=$(sbatch --parsable --dependency="afterok:$array" "$here/slurm-stitch.sh" "$n" "$prefix" "$out")
echo "tiles: job $array, stitch: job $stitch"
