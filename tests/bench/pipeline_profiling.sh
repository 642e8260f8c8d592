#!/usr/bin/env bash
# `make bench` part: the laser-profiling chain as the deployment pipeline runs it on the frames
# (triangulate --circles: points.ply and fitcircle's circles.csv in one pass; then raycast) on
# 1280x720 frames of lab-445, against the
# decode floor (only reading and decoding the same PNGs, same threads, with
# the decoder triangulate uses: io::read_image, libdeflate) and against the robot's 30 frames/s.
# The cv::imread floor (libpng + zlib, the floor before io/png) and the standalone fitcircle
# (triangulate --circles computes the same circles) are printed for reference.
# Each process's CPU time (user + sys, /usr/bin/time) is printed beside its wall time: on a
# shared machine the CPU ratio is the steadier figure.
# FRAMES frames (default 60) are simulated once.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${BUILD:-build}
FRAMES=${FRAMES:-60}
THREADS=${THREADS:-2}
BIN=$BUILD/bin
FLOOR=$BUILD/tests/bench/pipescan_decode_floor
D=$BUILD/bench-results/profiling-lab-445
for x in "$BIN/pipesim" "$BIN/triangulate" "$BIN/fitcircle" "$BIN/raycast" "$FLOOR"; do
  [ -x "$x" ] || { echo "bench: $x not built"; exit 0; }
done
mkdir -p "$BUILD/bench-results"
if [ ! -f "$D/frames/frames.csv" ] || [ "$(($(wc -l < "$D/frames/frames.csv") - 1))" -gt "$FRAMES" ] ||
   { [ "$(($(wc -l < "$D/frames/frames.csv") - 1))" -lt "$FRAMES" ] && [ "$(($(wc -l < "$D/frames/frames.csv") - 1))" != 75 ]; }; then
  "$BIN/pipesim" -q --force --frames-max "$FRAMES" --no-truth-maps samples/scenes/lab-445.yml "$D"
fi
# lab-445 has 75 frames: a larger FRAMES gets those (the rates divide by the frames there are).
HAVE=$(($(wc -l < "$D/frames/frames.csv") - 1))
if [ "$HAVE" != "$FRAMES" ]; then
  echo "bench: the scene has $HAVE frames (FRAMES=$FRAMES asked); timing those"
  FRAMES=$HAVE
fi
now() { date +%s.%N; }
# cpu <name> <command...>: run it, CPU seconds (user + sys) into $D/cpu.<name>.
cpu() {
  local name=$1; shift
  if [ -x /usr/bin/time ]; then /usr/bin/time -f "%U %S" -o "$D/cpu.$name" "$@"
  else "$@"; echo "0 0" > "$D/cpu.$name"; fi
}
# Warm the page cache so that both runs read from memory.
cat "$D"/frames/*/*.png > /dev/null
ti0=$(now); cpu imread "$FLOOR" "$D" "$THREADS" --imread; ti1=$(now)
t0=$(now); cpu floor "$FLOOR" "$D" "$THREADS"; t1=$(now)
cpu tri "$BIN/triangulate" -q --threads "$THREADS" --circles "$D/bench-circles.csv" "$D" "$D/bench-points.ply"; t2=$(now)
cpu fit "$BIN/fitcircle" -q "$D" "$D/bench-circles-fitcircle.csv"; t3=$(now)
cpu ray "$BIN/raycast" -q "$D" "$D/bench-points.ply" "$D/bench-rings"; t4=$(now)
same=1
cmp -s "$D/bench-circles.csv" "$D/bench-circles-fitcircle.csv" || { echo "bench: triangulate --circles and fitcircle disagree"; same=0; }
status=0
if /usr/bin/env python3 - "$FRAMES" "$t0" "$t1" "$t2" "$t3" "$t4" "$THREADS" "$ti0" "$ti1" "$D" "$same" <<'PY'
import sys
n = int(sys.argv[1]); t0, t1, t2, t3, t4 = map(float, sys.argv[2:7]); th = sys.argv[7]
floor, tri, fit, ray = t1 - t0, t2 - t1, t3 - t2, t4 - t3
imread = float(sys.argv[9]) - float(sys.argv[8])
d = sys.argv[10]
def cpu(name):
    try:
        return sum(map(float, open(f"{d}/cpu.{name}").read().split()[-2:]))
    except (OSError, ValueError):
        return 0.0
c = {k: cpu(k) for k in ("imread", "floor", "tri", "fit", "ray")}
chain = tri + ray
c_chain = c["tri"] + c["ray"]
def ms(k): return 1000 * c[k] / n
print(f"profiling chain lab-445 1280x720, {n} frames, {th} threads (wall; CPU = user + sys per frame):")
print(f"  (cv::imread floor   {imread:6.2f} s  {n / imread:6.1f} frames/s  CPU {ms('imread'):5.1f} ms: reference only)")
print(f"  decode floor        {floor:6.2f} s  {n / floor:6.1f} frames/s  CPU {ms('floor'):5.1f} ms")
print(f"  triangulate --circles {tri:6.2f} s  {n / tri:6.1f} frames/s  CPU {ms('tri'):5.1f} ms  {tri / floor:4.2f}x floor")
print(f"  (fitcircle alone    {fit:6.2f} s  {n / fit:6.1f} frames/s  CPU {ms('fit'):5.1f} ms: reference, one thread; its work is in the line above)")
print(f"  raycast             {ray:6.2f} s  {n / ray:6.1f} frames/s  CPU {ms('ray'):5.1f} ms")
cr = f"CPU {1000 * c_chain / n:5.1f} ms  {c_chain / c['floor']:4.2f}x floor CPU" if c["floor"] > 0 else ""
print(f"  chain (triangulate --circles, then raycast) {chain:6.2f} s  {n / chain:6.1f} frames/s  {chain / floor:4.2f}x floor, "
      f"{n / chain / 30:4.2f}x robot real time (30 frames/s); {cr}")
# Issue 4's target, by wall clock; a miss (or triangulate and fitcircle disagreeing) fails the
# script and so `make bench` (speed is never asserted in `make test`).
ok = n / chain > 30 and chain / floor <= 2.0
print(f"  target (faster than 30 frames/s, within 2x of the decode floor by wall clock): {'met' if ok else 'MISSED'}")
sys.exit(0 if ok and sys.argv[11] == "1" else 1)
PY
then :; else status=$?; fi
rm -rf "$D/bench-points.ply" "$D/bench-circles.csv" "$D/bench-circles-fitcircle.csv" "$D/bench-rings" "$D"/bench-*.meta.json "$D"/cpu.*
exit $status
