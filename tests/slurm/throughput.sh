#!/usr/bin/env bash
# Throughput of pipelines/submit on the one-node test cluster against pipelines/nightly
# (docs/pipeline.md, section Cluster): N copies of one deployment, processed from scratch by
# nightly (-j2), then by submit --wait with --cpus 2 (one task at a time on the 2-CPU node) and
# with --cpus 1 (two at a time, make -j1 each). Prints wall seconds and the overhead per task.
#
#   tests/slurm/throughput.sh <deployment> <bin> [N] [work dir]
set -euo pipefail
dep=$1 bin=$(cd "$2" && pwd) n=${3:-6} work=${4:-$(mktemp -d /tmp/pipescan-slurm-throughput.XXXXXX)}
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
mkdir -p "$work"
"$here/cluster.sh" start "$work/cluster" >/dev/null
trap '"$here/cluster.sh" stop "$work/cluster"' EXIT
export SLURM_CONF=$work/cluster/slurm.conf PIPESCAN_SUBMIT_POLL_S=1

fresh_root() {
  rm -rf "$work/root"
  mkdir -p "$work/root"
  for i in $(seq "$n"); do cp -a "$dep" "$work/root/dep$i"; rm -rf "$work/root/dep$i/derived"; done
}
timed() {
  local start end
  start=$(date +%s.%N)
  "$@" >"$work/last.log" 2>&1 || { cat "$work/last.log"; }
  end=$(date +%s.%N)
  awk -v a="$start" -v b="$end" 'BEGIN { print b - a }'
}
calc() { awk "BEGIN { print $1 }"; }

fresh_root
t_nightly=$(timed "$src/pipelines/nightly" "$work/root" --bin "$bin" -j 2)
fresh_root
t_c2=$(timed "$src/pipelines/submit" "$work/root" --bin "$bin" --cpus 2 --wait)
grep -q "submit: $n ok" "$work/last.log" || { cat "$work/last.log"; exit 1; }
fresh_root
t_c1=$(timed "$src/pipelines/submit" "$work/root" --bin "$bin" --cpus 1 --wait)
grep -q "submit: $n ok" "$work/last.log" || { cat "$work/last.log"; exit 1; }
printf 'folders: %d\nnightly -j2: %.1f s (%.2f s a folder)\n' "$n" "$t_nightly" "$(calc "$t_nightly / $n")"
printf 'submit --cpus 2: %.1f s (overhead %.2f s a task)\n' "$t_c2" "$(calc "($t_c2 - $t_nightly) / $n")"
printf 'submit --cpus 1: %.1f s (%.2f s a folder)\n' "$t_c1" "$(calc "$t_c1 / $n")"
