#!/usr/bin/env bash
# A test of the suite itself: runs the tests of a GoogleTest binary that use peer tools (MeshLab,
# PCL's tools, exrheader, Chromium, python3 with VTK or scikit-learn) with PATH=/nonexistent,
# as on a machine without them, and passes when the run exits 0 and every selected test was
# skipped. A skip written in a helper (it returns from the helper, and the test fails on), or a
# peer looked up outside PATH (the test runs instead of skipping), makes it fail.
#   without_peers.sh <test binary> <gtest filter>
set -uo pipefail
bin=$1 filter=$2
out=$(env PATH=/nonexistent "$bin" --gtest_filter="$filter" 2>&1)
rc=$?
ran=$(grep -c '^\[ RUN      \]' <<<"$out")
skipped=$(grep -cE '^\[  SKIPPED \] [A-Za-z0-9_]+\.[A-Za-z0-9_/]+ \(' <<<"$out")
fail() {
  printf '%s\n' "$out"
  echo "without_peers: $*" >&2
  exit 1
}
[ "$rc" -eq 0 ] || fail "$bin exited $rc with PATH=/nonexistent (a test did not skip its absent peer)"
[ "$ran" -gt 0 ] || fail "the filter '$filter' selects no test of $bin"
[ "$skipped" -eq "$ran" ] || fail "$skipped of the $ran tests skipped: each selected test uses a peer and must skip without it"
grep -E '^\[  SKIPPED \]|not on PATH' <<<"$out"
echo "without_peers: $ran tests of $(basename "$bin") skipped with PATH=/nonexistent"
