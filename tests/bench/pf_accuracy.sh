#!/bin/sh
# pflocalise's accuracy and ablation tables over 20 test runs (docs/rfid-localisation.md):
# the slow e2e suite with more seeds, a GP model trained on five other runs, every ablation row,
# the ablations with gptrain models too (one per scene variant). The accuracy test and the
# ablations run as two processes (the machine's 2 cores); the ablations start once the accuracy
# test has trained the shared model. CI runs the same tests with 3 seeds, one training run, the
# oracle for the ablations and their cheap rows.
#   tests/bench/pf_accuracy.sh [build-dir]     -> <build>/pf-results/{accuracy.csv,ablation.md,*.png,*.log}
set -eu
BUILD=${1:-build}
export PIPESCAN_PF_SEEDS=${PIPESCAN_PF_SEEDS:-20} PIPESCAN_PF_TRAIN_RUNS=${PIPESCAN_PF_TRAIN_RUNS:-5}
export PIPESCAN_PF_ABLATION=${PIPESCAN_PF_ABLATION:-1} PIPESCAN_PF_ABLATION_MODEL=${PIPESCAN_PF_ABLATION_MODEL:-gp}
OUT="$BUILD/pf-results"
mkdir -p "$OUT"
"$BUILD/tests/e2e_tests" --gtest_filter='PflocaliseE2E.FieldRun*' >"$OUT/accuracy.log" 2>/dev/null &
acc=$!
model="$OUT/pf-field-1.0-gp$PIPESCAN_PF_TRAIN_RUNS.json"
if [ "$PIPESCAN_PF_TRAIN_RUNS" -gt 1 ] && [ "$PIPESCAN_PF_ABLATION_MODEL" = gp ]; then
  while [ ! -f "$model" ] && kill -0 $acc 2>/dev/null; do sleep 5; done
fi
"$BUILD/tests/e2e_tests" --gtest_filter='PflocaliseE2E.Ablations' >"$OUT/ablation.log" 2>/dev/null || status=1
wait $acc || status=1
cat "$OUT/accuracy.log" "$OUT/ablation.log" | grep -E 'model, |seed|^\||ratios|FAILED' || true
echo "tables: $OUT/"
exit ${status:-0}
