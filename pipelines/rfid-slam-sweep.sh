#!/bin/bash
# The long RFID SLAM sweeps behind docs/rfid-slam.md (not run by ctest):
#   seeds  : field-600-50m-rfid-slam.yml, seeds 1..N at 0.1 m/s (thesis Table 4.1): rfidslam with
#            the lab GP model (RSSI + phase), rfidslam RSSI only (kernel lab model), pflocalise with
#            the lab model moved onto the true tags (known terrain), encoder only
#   speeds : 0.1 .. 0.5 m/s, seeds 1..M each (thesis fig. 4.7)
#   false  : injected false matches with and without the robust loss
#   handover: re-run on the first run's map (--tag-prior), and pflocalise on that map
# Usage: pipelines/rfid-slam-sweep.sh BIN OUT [N=20] [M=5]
#   SECTIONS="seeds speeds false handover" (default all) runs only those (their CSVs are redone).
# Writes OUT/*.csv (one row per run) and prints the tables. Validation seeds (parameter choice)
# were 101..104; the test seeds here are 1..N.
set -euo pipefail
BIN=${1:?bin dir}; OUT=${2:?out dir}; N=${3:-20}; M=${4:-5}
HERE=$(cd "$(dirname "$0")/.." && pwd)
SC=$HERE/samples/scenes
PY=/usr/bin/python3
EVAL=$HERE/pipelines/rfid-slam-eval.py
mkdir -p "$OUT"
[ -d "$OUT/lab" ] || "$BIN/pipesim" -q --no-frames --seed 1 "$SC/lab-rfid-field-tags.yml" "$OUT/lab"
[ -f "$OUT/lab-gp.json" ] || "$BIN/gptrain" -q "$OUT/lab" "$OUT/lab-gp.json" > /dev/null
sim() {  # scene seed -> deployment folder
  local d=$OUT/runs/$(basename "$1" .yml)-s$2
  [ -d "$d" ] || "$BIN/pipesim" -q --no-frames --seed "$2" "$1" "$d"
  echo "$d"
}
run() {  # name scene seed lab-model [rfidslam options...]
  local name=$1 scene=$2 seed=$3 lab=$4; shift 4
  local d; d=$(sim "$scene" "$seed")
  if "$BIN/rfidslam" -q "$d" "$lab" "$OUT/tmp_poses.csv" "$OUT/tmp_tags.csv" --plot none "$@" 2>/dev/null; then
    $PY "$EVAL" "$d" "$OUT/tmp_poses.csv" "$OUT/tmp_tags.csv" "$name" "$seed" >> "$OUT/$name.csv"
  else
    echo "$name,$seed,error" >> "$OUT/$name.csv"
  fi
}
run_pf() {  # name scene seed tags-file: pflocalise with the lab model moved onto these tags
  local name=$1 scene=$2 seed=$3 tags=$4
  local d; d=$(sim "$scene" "$seed")
  if "$BIN/pflocalise" -q "$d" "$OUT/lab-gp.json" "$OUT/tmp_pf.csv" --tag-map "$tags" --encoder-out - 2>/dev/null; then
    $PY "$EVAL" "$d" "$OUT/tmp_pf.csv" "$d/truth/tags.csv" "$name" "$seed" >> "$OUT/$name.csv"
  else
    echo "$name,$seed,error" >> "$OUT/$name.csv"
  fi
}
F=$SC/field-600-50m-rfid-slam.yml
SECTIONS=${SECTIONS:-seeds speeds false handover}
has() { [[ " $SECTIONS " == *" $1 "* ]]; }
if has seeds; then
rm -f "$OUT"/{seeds,seeds_rssi,pf_true}.csv
for s in $(seq 1 "$N"); do
  run seeds "$F" "$s" "$OUT/lab-gp.json"
  run seeds_rssi "$F" "$s" "$OUT/lab"
  run_pf pf_true "$F" "$s" "$(sim "$F" "$s")/truth/tags.csv"
done
fi
if has speeds; then
rm -f "$OUT"/speed_*.csv
for v in 0.1 0.2 0.3 0.4 0.5; do
  sed "s/  speed_mps: 0.1$/  speed_mps: $v/" "$F" > "$OUT/field-v$v.yml"
  for s in $(seq 1 "$M"); do run "speed_$v" "$OUT/field-v$v.yml" "$s" "$OUT/lab-gp.json"; done
done
fi
if has false; then
rm -f "$OUT"/false_*.csv
for s in $(seq 1 "$M"); do
  run false_cauchy "$F" "$s" "$OUT/lab-gp.json" --false-matches 100 --false-match-seed "$s"
  run false_none "$F" "$s" "$OUT/lab-gp.json" --false-matches 100 --false-match-seed "$s" --loss none --max-outlier-frac 1
  run false_huber "$F" "$s" "$OUT/lab-gp.json" --false-matches 100 --false-match-seed "$s" --loss huber --max-outlier-frac 1
done
fi
if has handover; then
rm -f "$OUT"/handover_*.csv
# Hand-over: run 1's map (seed 1) as the tag prior of later runs, and as pflocalise's known terrain.
d1=$(sim "$F" 1)
"$BIN/rfidslam" -q "$d1" "$OUT/lab-gp.json" "$OUT/map_poses.csv" "$OUT/map.csv" --handover-model "$OUT/map_model.json" --plot none 2>/dev/null
for s in $(seq 2 "$((M + 1))"); do
  run handover_rerun "$F" "$s" "$OUT/lab-gp.json" --tag-prior "$OUT/map.csv"
  run_pf handover_pf "$F" "$s" "$OUT/map.csv"
done
fi
$PY "$EVAL" --table "$OUT"
