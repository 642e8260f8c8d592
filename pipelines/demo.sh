#!/usr/bin/env bash
# `make demo`: simulate the default sample deployment and run the deployment pipeline on it,
# doing what exists so far and saying plainly what does not exist yet.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
BIN=$BUILD/bin
SCENE=${SCENE:-samples/scenes/lab-445.yml}
OUT=${OUT:-demo/$(basename "$SCENE" .yml)}
SEED=${SEED:-1}

if [ -x "$BIN/pipesim" ] && [ -f "$SCENE" ]; then
  if [ -f "$OUT/frames/frames.csv" ] || [ -f "$OUT/rfid/reads.csv" ]; then
    echo "demo: $OUT already simulated (rm -rf $OUT to redo)"
  else
    rm -rf "$OUT"
    echo "demo: simulating $SCENE into $OUT (seed $SEED)"
    "$BIN/pipesim" --seed "$SEED" "$SCENE" "$OUT"
  fi
else
  echo "demo: not there yet: pipesim (the simulator) is not built, so there is no sample deployment to process"
  exit 0
fi

echo "demo: validating $OUT"
"$BIN/checkdeploy" "$OUT"

if [ -f pipelines/deployment.mk ]; then
  make -f pipelines/deployment.mk DEPLOY="$OUT" BIN="$BIN"
else
  echo "demo: not there yet: the deployment pipeline (pipelines/deployment.mk: triangulate, fitcircle,"
  echo "      raycast, heatmap ...) does not exist yet; the simulated deployment is the output for now"
fi

echo
echo "demo outputs:"
echo "  deployment (input contract):   $OUT/"
echo "    metadata and calibration:    $OUT/deployment.yml, $OUT/calib/stereo.yml"
[ -d "$OUT/frames" ] && echo "    frames:                      $OUT/frames/{left,right,rgb}/ ($(ls "$OUT/frames/left" | wc -l) per camera)"
[ -d "$OUT/odometry" ] && echo "    odometry:                    $OUT/odometry/"
[ -d "$OUT/rfid" ] && echo "    rfid:                        $OUT/rfid/"
[ -d "$OUT/truth" ] && echo "  ground truth:                  $OUT/truth/"
if [ -d "$OUT/derived" ]; then
  echo "  derived outputs:               $OUT/derived/"
  find "$OUT/derived" -maxdepth 2 -type f ! -name '*.meta.json' ! -name '*.log' | sort | sed 's/^/    /'
fi
if [ -f "$OUT/derived/report.html" ]; then
  echo "  summary page (open in a browser): $OUT/derived/report.html"
fi
