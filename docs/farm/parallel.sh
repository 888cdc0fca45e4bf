#!/bin/bash
# GNU parallel over ssh hosts (each with machband and the scene at the same path, and a
# shared output folder), or over local job slots with HOSTS=':' (the local machine).
#
#   HOSTS=render1,render2 docs/farm/parallel.sh frames scene.toml 1-24 'out/f_####.png'
#   HOSTS=: docs/farm/parallel.sh tiles scene.toml 8 out/big.exr
#
# The lines that matter:
#   frames: parallel -S "$HOSTS" machband render SCENE --frames {} --skip-existing -o OUT ::: 1 2 ... 24
#   tiles:  parallel -S "$HOSTS" machband render SCENE --tile {}/N -o PREFIX.{}.EXT ::: 0 ... N-1
#           then machband stitch -o OUT PREFIX.*.EXT
# parallel's --halt now,fail=1 stops at the first failure and passes its exit code on.
set -euo pipefail
mode=$1
scene=$2
what=$3
out=$4
m=${MACHBAND:-machband}
hosts=${HOSTS:-:}
jobs=${JOBS:-1}
case $mode in
frames)
    first=${what%-*}
    last=${what#*-}
    parallel --halt now,fail=1 -j "$jobs" -S "$hosts" \
        "$m" render "$scene" --frames {} --skip-existing --threads 1 -o "$out" \
        ::: $(seq "$first" "$last")
    ;;
tiles)
    ext=${out##*.}
    prefix="${out%.*}.tile"
    parallel --halt now,fail=1 -j "$jobs" -S "$hosts" \
        "$m" render "$scene" --tile {}/"$what" --threads 1 -o "$prefix.{}.$ext" \
        ::: $(seq 0 $((what - 1)))
    tiles=()
    for ((i = 0; i < what; i++)); do tiles+=("$prefix.$i.$ext"); done
    "$m" stitch -o "$out" "${tiles[@]}"
    ;;
*)
    echo "usage: $0 frames|tiles SCENE RANGE|N OUT" >&2
    exit 2
    ;;
esac
