#!/usr/bin/env bash
# A test of the build itself: executables load only the heavy libraries they use (start-up:
# docs/development.md, unity batches and test::imread). Each rule is a library pattern and the
# executables allowed to need it; every other executable given must not list it as NEEDED.
#   check_needed.sh <pattern> <allowed names, comma-separated or -> <executable>...
set -uo pipefail
pattern=$1 allowed_names=$2
shift 2
bad=""
for exe in "$@"; do
  needed=$(readelf -d "$exe" 2>/dev/null | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p') ||
    { echo "check_needed: cannot read $exe" >&2; exit 1; }
  [ -n "$needed" ] || { echo "check_needed: $exe has no NEEDED entries (not a dynamic executable?)" >&2; exit 1; }
  name=$(basename "$exe")
  hits=$(grep -E "$pattern" <<<"$needed" | tr '\n' ' ')
  if [ -n "$hits" ] && [[ ",$allowed_names," != *",$name,"* ]]; then bad+="  $name: $hits"$'\n'; fi
done
if [ -n "$bad" ]; then
  printf 'check_needed: executables other than %s that load %s:\n%s' "$allowed_names" "$pattern" "$bad" >&2
  exit 1
fi
echo "check_needed: $# executables; $pattern only in: $allowed_names"
