#!/usr/bin/env bash
# `make bench` part: the laser-profiling chain (triangulate + raycast) on 1280x720 frames of
# lab-445, against the decode floor (only reading and decoding the same PNGs, same threads, with
# the decoder triangulate uses: io::read_image, libdeflate) and against the robot's 30 frames/s.
# The cv::imread floor (libpng + zlib, the floor before io/png) is printed for reference.
# FRAMES frames (default 60) are simulated once.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${BUILD:-build}
FRAMES=${FRAMES:-60}
THREADS=${THREADS:-2}
BIN=$BUILD/bin
FLOOR=$BUILD/tests/bench/pipescan_decode_floor
D=$BUILD/bench-results/profiling-lab-445
for x in "$BIN/pipesim" "$BIN/triangulate" "$BIN/raycast" "$FLOOR"; do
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
# Warm the page cache so that both runs read from memory.
cat "$D"/frames/*/*.png > /dev/null
ti0=$(now); "$FLOOR" "$D" "$THREADS" --imread; ti1=$(now)
t0=$(now); "$FLOOR" "$D" "$THREADS"; t1=$(now)
"$BIN/triangulate" -q --threads "$THREADS" "$D" "$D/bench-points.ply"; t2=$(now)
"$BIN/raycast" -q "$D" "$D/bench-points.ply" "$D/bench-rings"; t3=$(now)
/usr/bin/env python3 - "$FRAMES" "$t0" "$t1" "$t2" "$t3" "$THREADS" "$ti0" "$ti1" <<'PY'
import sys
n = int(sys.argv[1]); t0, t1, t2, t3 = map(float, sys.argv[2:6]); th = sys.argv[6]
floor, tri, ray = t1 - t0, t2 - t1, t3 - t2
imread = float(sys.argv[8]) - float(sys.argv[7])
chain = tri + ray
print(f"profiling chain lab-445 1280x720, {n} frames, {th} threads:")
print(f"  (cv::imread floor   {imread:6.2f} s  {n / imread:6.1f} frames/s: reference only)")
print(f"  decode floor        {floor:6.2f} s  {n / floor:6.1f} frames/s")
print(f"  triangulate         {tri:6.2f} s  {n / tri:6.1f} frames/s  {tri / floor:4.2f}x floor")
print(f"  raycast             {ray:6.2f} s  {n / ray:6.1f} frames/s")
print(f"  chain               {chain:6.2f} s  {n / chain:6.1f} frames/s  {chain / floor:4.2f}x floor, "
      f"{n / chain / 30:4.2f}x robot real time (30 frames/s)")
PY
rm -rf "$D/bench-points.ply" "$D/bench-rings"
