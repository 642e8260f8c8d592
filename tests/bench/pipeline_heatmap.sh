#!/usr/bin/env bash
# `make bench` part: heatmap on synthetic raycast output (tests/bench/gen_rings.cpp, not pipesim)
# for LENGTHS metres of pipe at the robot's rate, 1000 rays x 30 fps x 0.2 m/s (100 m = 15001
# rings, 15 M profile rows). Wall time and peak RSS (/usr/bin/time) of:
#   parse     gen_rings --parse: profiles.csv through the strict CSV reader, nothing else (the baseline)
#   grid      heatmap with every output off: map::load_grid and the colour range
#   +png+exr  the sheets and heatmap.exr
#   +ply      and cloud_heat.ply, mesh.ply
#   all       and pipe.vtk (as single files: --section-m 0)
#   sections  the default run: a grid longer than 20 m per 10 m section with an overview
# Results in $BUILD/bench-results/heatmap.txt; the large files are removed afterwards.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${BUILD:-build}
LENGTHS=${LENGTHS:-"10 100"}
WORK=$BUILD/bench-results/heatmap-work
RESULT=$BUILD/bench-results/heatmap.txt
if [ ! -x "$BUILD/bin/heatmap" ] || [ ! -x "$BUILD/tests/bench/gen_rings" ]; then
  echo "bench: heatmap or gen_rings not built"
  exit 0
fi
if [ ! -x /usr/bin/time ]; then
  echo "bench: heatmap needs GNU time for peak memory: apt-get install time"
  exit 0
fi
rm -rf "$WORK"
mkdir -p "$WORK"
: > "$RESULT"
measure() {  # <label> <command...>: wall s and peak MB, appended to $RESULT
  local label=$1
  shift
  if ! /usr/bin/time -f "%e %M" -o "$WORK/time.txt" "$@" > /dev/null 2> "$WORK/stderr.txt"; then
    cat "$WORK/stderr.txt"
    exit 1
  fi
  read -r s kb < "$WORK/time.txt"
  echo "$label $s $((kb / 1024))" >> "$WORK/rows.txt"
}
for L in $LENGTHS; do
  dep=$WORK/p$L
  "$BUILD/tests/bench/gen_rings" "$dep" "$L" > /dev/null
  rings=$dep/derived/rings
  : > "$WORK/rows.txt"
  measure parse "$BUILD/tests/bench/gen_rings" --parse "$rings"
  measure grid "$BUILD/bin/heatmap" --no-png --no-exr --no-ply --no-vtk "$dep" "$rings" "$dep/derived"
  measure +png+exr "$BUILD/bin/heatmap" --no-ply --no-vtk "$dep" "$rings" "$dep/derived"
  measure +ply "$BUILD/bin/heatmap" --section-m 0 --no-vtk "$dep" "$rings" "$dep/derived"
  measure all "$BUILD/bin/heatmap" --section-m 0 "$dep" "$rings" "$dep/derived"
  sizes=$(du -sm "$rings/profiles.csv" "$dep/derived/heatmap" "$dep/derived/cloud_heat.ply" "$dep/derived/mesh.ply" \
            "$dep/derived/pipe.vtk" | awk '{printf "%s %s MB; ", $2, $1}' | sed "s|$dep/derived/||g")
  measure sections "$BUILD/bin/heatmap" "$dep" "$rings" "$dep/derived"
  if [ -d "$dep/derived/sections" ]; then
    sizes="$sizes sectioned: $(du -sm "$dep/derived/sections" "$dep/derived/mesh_overview.ply" "$dep/derived/pipe.vtk" |
              awk '{printf "%s %s MB; ", $2, $1}' | sed "s|$dep/derived/||g")"
  fi
  {
    echo "heatmap, $L m ($(($(wc -l < "$rings/rings.csv") - 1)) rings x 1000 rays): $sizes"
    awk 'NR == 1 { base = $2 } { printf "  %-9s %7.2f s  %5.2fx parse  peak %5d MB\n", $1, $2, $2 / base, $3 }' "$WORK/rows.txt"
  } | tee -a "$RESULT"
  rm -rf "$dep"
done
rm -rf "$WORK"
