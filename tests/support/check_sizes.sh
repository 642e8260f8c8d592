#!/usr/bin/env bash
# A test of the code base itself: no source of libcore, tools or tests over 1000 lines
# (docs/development.md: split a file along the stages it already marks).
#   check_sizes.sh <source dir>
set -uo pipefail
cd "$1" || exit 1
list=$(find libcore tools tests -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.js' -o -name '*.mjs' \) -print) ||
  { echo "check_sizes: cannot list the sources under $1" >&2; exit 1; }
over=""
while IFS= read -r f; do
  [ -n "$f" ] || continue
  n=$(wc -l < "$f") || { echo "check_sizes: cannot read $f" >&2; exit 1; }
  [ "$n" -le 1000 ] || over+="  $f: $n lines"$'\n'
done <<<"$list"
if [ -n "$over" ]; then
  printf 'check_sizes: sources over 1000 lines:\n%s' "$over" >&2
  exit 1
fi
echo "check_sizes: every source of libcore, tools and tests is at most 1000 lines ($(grep -c . <<<"$list") files)"
