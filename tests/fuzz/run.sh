#!/usr/bin/env bash
# Runs the libFuzzer targets (docs/reliability.md), `make fuzz` and `make fuzz-smoke`:
#   tests/fuzz/run.sh <fuzz build> <tools bin> <seconds per target> [smoke]
# <fuzz build>: the -DPIPESCAN_FUZZ=ON build folder (fuzz/fuzz_<target>, fuzz/fuzz_seeds);
# <tools bin>: a build's bin/ whose pipesim, gptrain and triangulate make the seed deployments
# (the Release build: fast). Seeds go to <fuzz build>/seeds/ (made once), new inputs to
# <fuzz build>/corpus/<target>/ (kept between runs; a smoke run starts from the seeds alone),
# crashes to <fuzz build>/crashes/<target>-crash-*, logs to <fuzz build>/logs/<target>.log.
# FUZZ_TARGETS (space-separated) narrows the targets, FUZZ_JOBS (default 2) runs that many at
# once. Exits 1 when any target found something (crash, sanitizer report, non-pipescan
# exception, timeout, out of memory), naming the input to reproduce it with.
set -euo pipefail

FZ=$(cd "$1" && pwd)
TOOLS=$(cd "$2" && pwd)
SECONDS_EACH=$3
MODE=${4:-fuzz}
SRC=$(cd "$(dirname "$0")/../.." && pwd)
JOBS=${FUZZ_JOBS:-2}
TARGETS=${FUZZ_TARGETS:-$(cat "$FZ/fuzz/targets.txt")}

# ---- seeds: a 2-frame lab deployment, an RFID training run and its model, the points of the
# first, the scene files, align.json seeds.
if [ ! -f "$FZ/seeds/.done" ]; then
  echo "fuzz: making seed corpora in $FZ/seeds"
  src="$FZ/seed-src"
  rm -rf "$src" "$FZ/seeds"
  mkdir -p "$src"
  "$TOOLS/pipesim" -q "$SRC/samples/scenes/lab-445.yml" "$src/lab" --frames-max 2 --no-truth-maps --threads 2
  "$TOOLS/pipesim" -q "$SRC/samples/scenes/lab-rfid-5m.yml" "$src/rfid" --no-truth-maps
  "$TOOLS/gptrain" -q "$src/rfid" "$src/model.json" > /dev/null
  "$TOOLS/triangulate" -q "$src/lab" "$src/points.ply"
  "$FZ/fuzz/fuzz_seeds" "$FZ/seeds" "$src/lab" "$src/rfid" "$src/model.json" "$src/points.ply" \
    "$SRC"/samples/scenes/*.yml "$SRC"/tests/data/scenes/*.yml "$SRC"/tests/fuzz/seeds/*.json
  rm -rf "$src"
  touch "$FZ/seeds/.done"
fi

# Largest input libFuzzer makes, and the dictionary, per target.
max_len() {
  case $1 in
    png) echo 12288 ;;
    ply | points_ply | gp_model | align_json) echo 16384 ;;
    scene_yml | stereo_yml) echo 8192 ;;
    *) echo 4096 ;;
  esac
}
dict() {
  case $1 in
    png) echo "$SRC/tests/fuzz/png.dict" ;;
    ply | points_ply) echo "$SRC/tests/fuzz/ply.dict" ;;
    deployment_yml | stereo_yml | scene_yml) echo "$SRC/tests/fuzz/yaml.dict" ;;
    gp_model | align_json) echo "$SRC/tests/fuzz/json.dict" ;;
  esac
}

# Inputs per target in a smoke run: about 5 s each on the 2-core machine under ASan.
smoke_runs() {
  case $1 in
    png | ply) echo 2000 ;;
    deployment_yml | stereo_yml | scene_yml) echo 8000 ;;
    *) echo 20000 ;;
  esac
}

corpus_dir() { if [ "$MODE" = smoke ]; then echo "$FZ/corpus-smoke/$1"; else echo "$FZ/corpus/$1"; fi; }

mkdir -p "$FZ/logs" "$FZ/crashes"
run_one() {
  local t=$1 corpus
  corpus=$(corpus_dir "$t")
  [ "$MODE" = smoke ] && rm -rf "$corpus"
  mkdir -p "$corpus" "$FZ/seeds/$t"
  local d
  d=$(dict "$t")
  local args=(-timeout=20 -rss_limit_mb=2048 -max_len="$(max_len "$t")"
              -print_final_stats=1 -artifact_prefix="$FZ/crashes/$t-")
  # A smoke run (make test) is the same every time: a fixed seed and number of inputs (the
  # time only caps it), so it cannot pass or fail by chance.
  if [ "$MODE" = smoke ]; then
    args+=(-seed=1 -runs="$(smoke_runs "$t")" -max_total_time=120)
  else
    args+=(-max_total_time="$SECONDS_EACH")
  fi
  [ -n "$d" ] && args+=(-dict="$d")
  local rc=0
  "$FZ/fuzz/fuzz_$t" "${args[@]}" "$corpus" "$FZ/seeds/$t" > "$FZ/logs/$t.log" 2>&1 || rc=$?
  echo "$rc" > "$FZ/logs/$t.rc"
}

start=$(date +%s)
running=0
for t in $TARGETS; do
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$JOBS" ]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait

failed=0
printf '%-16s %10s %8s %8s %6s  %s\n' target executions exec/s corpus cov result
for t in $TARGETS; do
  log="$FZ/logs/$t.log"
  rc=$(cat "$FZ/logs/$t.rc" 2>/dev/null || echo 99)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  corp=$(ls "$(corpus_dir "$t")" 2>/dev/null | wc -l)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  if [ "$rc" = 0 ]; then
    result=ok
  else
    result="FAILED (exit $rc): see $log"
    failed=1
  fi
  printf '%-16s %10s %8s %8s %6s  %s\n' "$t" "${execs:-?}" "${rate:-?}" "$corp" "${cov:-?}" "$result"
  if [ "$rc" != 0 ]; then
    grep -E 'FINDING|ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error|SUMMARY' "$log" | head -5 | sed 's/^/    /'
    grep -o "Test unit written to .*" "$log" | sed 's/^/    /' | head -1
  fi
done
if [ "$MODE" = smoke ]; then each="a fixed number of inputs (seed 1)"; else each="$SECONDS_EACH s"; fi
echo "fuzz: $(($(date +%s) - start)) s for $(echo $TARGETS | wc -w) targets, $each each, $JOBS at once"
exit $failed
