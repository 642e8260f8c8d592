#!/bin/bash
# The long RFID SLAM sweeps behind docs/rfid-slam.md (not run by ctest):
#   seeds  : field-600-50m-rfid-slam.yml, seeds 1..N at 0.1 m/s: rfidslam vs encoder-only
#   speeds : 0.1 .. 0.5 m/s, seeds 1..M each (thesis fig. 4.7)
#   false  : injected false matches with and without the robust loss
# Usage: pipelines/rfid-slam-sweep.sh BIN OUT [N=20] [M=5]
# Writes OUT/*.csv (one row per run) and prints the tables.
set -euo pipefail
BIN=${1:?bin dir}; OUT=${2:?out dir}; N=${3:-20}; M=${4:-5}
HERE=$(cd "$(dirname "$0")/.." && pwd)
SC=$HERE/samples/scenes
PY=/usr/bin/python3
EVAL=$HERE/pipelines/rfid-slam-eval.py
mkdir -p "$OUT"
[ -d "$OUT/lab" ] || "$BIN/pipesim" -q --no-frames --seed 1 "$SC/lab-rfid-field-tags.yml" "$OUT/lab"
run() {  # name scene seed [rfidslam options...]
  local name=$1 scene=$2 seed=$3; shift 3
  local d=$OUT/runs/$(basename "$scene" .yml)-s$seed
  [ -d "$d" ] || "$BIN/pipesim" -q --no-frames --seed "$seed" "$scene" "$d"
  local t0; t0=$(date +%s.%N)
  if "$BIN/rfidslam" -q "$d" "$OUT/lab" "$OUT/tmp_poses.csv" "$OUT/tmp_tags.csv" --plot none "$@" 2>/dev/null; then
    $PY "$EVAL" "$d" "$OUT/tmp_poses.csv" "$OUT/tmp_tags.csv" "$name" "$seed" >> "$OUT/$name.csv"
  else
    echo "$name,$seed,error" >> "$OUT/$name.csv"
  fi
}
rm -f "$OUT"/{seeds,speed_*,false_*}.csv
for s in $(seq 1 "$N"); do run seeds "$SC/field-600-50m-rfid-slam.yml" "$s"; done
for v in 0.1 0.2 0.3 0.4 0.5; do
  sed "s/  speed_mps: 0.1$/  speed_mps: $v/" "$SC/field-600-50m-rfid-slam.yml" > "$OUT/field-v$v.yml"
  for s in $(seq 1 "$M"); do run "speed_$v" "$OUT/field-v$v.yml" "$s"; done
done
for s in $(seq 1 "$M"); do
  run false_cauchy "$SC/field-600-50m-rfid-slam.yml" "$s" --false-matches 100 --false-match-seed "$s"
  run false_none "$SC/field-600-50m-rfid-slam.yml" "$s" --false-matches 100 --false-match-seed "$s" --loss none --max-outlier-frac 1
  run false_huber "$SC/field-600-50m-rfid-slam.yml" "$s" --false-matches 100 --false-match-seed "$s" --loss huber --max-outlier-frac 1
done
$PY "$EVAL" --table "$OUT"
