#!/usr/bin/env bash
# `make bench` part: pipesim end to end on lab-445 at 1280x720 (render + PNG writing on all
# cores), first FRAMES frames; prints frames/s from the run's sidecar summary.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${BUILD:-build}
FRAMES=${FRAMES:-20}
OUT=$BUILD/bench-results/pipesim-lab-445
[ -x "$BUILD/bin/pipesim" ] || { echo "bench: pipesim not built"; exit 0; }
mkdir -p "$BUILD/bench-results"
"$BUILD/bin/pipesim" -q --force --frames-max "$FRAMES" --no-truth-maps samples/scenes/lab-445.yml "$OUT"
python3 - "$OUT/deployment.yml.meta.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["summary"]
print(f"pipesim lab-445 {s['image_size']}: {s['frames']} frames in {s['render_s']:.1f} s = "
      f"{s['frames_per_s']:.2f} frames/s ({s['threads']} threads)")
PY
