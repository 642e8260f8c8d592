#!/bin/sh
# pflocalise's accuracy and ablation tables over 20 test runs (docs/rfid-localisation.md):
# the slow e2e suite with more seeds, a GP model trained on two runs and every ablation row.
# CI runs the same tests with 3 seeds, one training run and the cheap ablation rows.
#   tests/bench/pf_accuracy.sh [build-dir]     -> <build>/pf-results/{accuracy.csv,ablation.md,*.png}
set -eu
BUILD=${1:-build}
PIPESCAN_PF_SEEDS=${PIPESCAN_PF_SEEDS:-20} PIPESCAN_PF_TRAIN_RUNS=${PIPESCAN_PF_TRAIN_RUNS:-2} \
PIPESCAN_PF_ABLATION=${PIPESCAN_PF_ABLATION:-1} \
  "$BUILD/tests/e2e_tests" --gtest_filter='PflocaliseE2E.FieldRun*:PflocaliseE2E.Ablations' 2>/dev/null
echo "tables: $BUILD/pf-results/"
