#!/bin/sh
# align-scans + compare-report on a synthetic 50 m pre/post pair (tests/bench/gen_align_pair.cpp):
# encoder poses (a +1.6 %, b -0.8 % scale error: 0.8 m / 0.4 m off at the end) and PF-like poses.
# Prints CPU time (user + sys), peak RSS and the registered error of b against a (truth/pose.csv).
#   tests/bench/align_50m.sh <build-dir> [length-m] [work-dir]
set -eu
BUILD=${1:?build dir}; LEN=${2:-50}; W=${3:-/tmp/pipescan-align-bench}
rm -rf "$W"; mkdir -p "$W"
"$BUILD/tests/bench/gen_align_pair" "$W" "$LEN"
for src in enc pf; do
  /usr/bin/time -f "align-scans $src: %U user %S sys s, %M kB peak" "$BUILD/bin/align-scans" -q --icp off \
    --poses-a "$W/a/$src.csv" --poses-b "$W/b/$src.csv" "$W/a" "$W/b" "$W/out-$src"
  /usr/bin/time -f "compare-report $src: %U user %S sys s, %M kB peak" "$BUILD/bin/compare-report" -q "$W/out-$src" "$W/out-$src/report.html"
  /usr/bin/python3 - "$W/out-$src/align.json" <<'PY'
import json, sys, math
j = json.load(open(sys.argv[1])); t = j['transform']
e = [w['chainage_error'] for w in j['windows']['list'] if w['ok'] and w['chainage_error']]
r = [x['b_registered_mm'] - x['a_pose_mm'] for x in e]
b = [x['b_pose_mm'] - x['a_pose_mm'] for x in e]
print("windows %d/%d applied %s; b - a before: %.1f .. %.1f mm; registered b - a: rms %.2f max %.2f mm; shift %.1f .. %.1f mm, sigma %.2f mm" % (
    len(e), len(j['windows']['list']), j['windows']['applied'], min(b), max(b),
    math.sqrt(sum(x * x for x in r) / len(r)), max(abs(x) for x in r), t['axial_shift_min_mm'], t['axial_shift_max_mm'], t['axial_sigma_mm']))
PY
done
