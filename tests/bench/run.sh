#!/usr/bin/env bash
# `make bench`: Google Benchmark suites, results as JSON beside the console table.
# docs/benchmarks.md reports them as ratios against named baselines.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${BUILD:-build}
mkdir -p "$BUILD/bench-results"
if [ -x "$BUILD/tests/bench/pipescan_bench" ]; then
  "$BUILD/tests/bench/pipescan_bench" --benchmark_out="$BUILD/bench-results/pipescan_bench.json" \
    --benchmark_out_format=json
else
  echo "bench: no benchmark binary built yet"
fi
# Every script runs; one that fails (a target missed, e.g. pipeline_profiling.sh's) fails the
# whole `make bench` at the end.
failed=""
for script in tests/bench/pipeline_*.sh; do
  [ -f "$script" ] || continue
  echo "bench: $script"
  BUILD=$BUILD bash "$script" || failed="$failed $script"
done
if [ -n "$failed" ]; then
  echo "bench: failed:$failed"
  exit 1
fi
