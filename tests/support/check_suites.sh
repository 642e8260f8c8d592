#!/usr/bin/env bash
# A test of the suite itself: the unit and cli binaries run under CTest one suite per process
# (tests/CMakeLists.txt, pipescan_add_suites), the suites found by a scan of the sources. This
# fails when the binary holds a suite the scan did not register (its tests would never run):
# re-run cmake, or write the TEST(...) line as the scan expects (tests/CMakeLists.txt).
#   check_suites.sh <test binary> <registered suite>...
set -uo pipefail
bin=$1
shift
listed=$("$bin" --gtest_list_tests) || { echo "check_suites: $bin --gtest_list_tests failed" >&2; exit 1; }
# "Suite." lines (indented lines are the tests); "Prefix/Suite." for instantiated suites.
suites=$(grep -v '^ ' <<<"$listed" | grep '\.$' | sed -e 's/\.$//' -e 's#^.*/##' | sort -u)
missing=""
for s in $suites; do
  found=0
  for r in "$@"; do [ "$r" = "$s" ] && found=1 && break; done
  [ "$found" -eq 1 ] || missing="$missing $s"
done
if [ -n "$missing" ]; then
  echo "check_suites: $(basename "$bin") has suites no CTest test runs:$missing" >&2
  exit 1
fi
echo "check_suites: $(echo "$suites" | wc -w) suites of $(basename "$bin"), each run by a CTest test"
