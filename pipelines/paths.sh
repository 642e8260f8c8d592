# shellcheck shell=bash
# Path safety for the pipelines' shell drivers (sourced; docs/pipeline.md, section Paths): the
# same rule as pipelines/common.mk's check_path and pipelines/nightly's.

# The characters of a path the pipeline can carry (common.mk's rule): ASCII letters and digits,
# `. _ - + , @ /` and non-ASCII (UTF-8) bytes. Prints the path's other characters (none: safe).
unsafe_chars() {
  local rest
  rest=$(printf '%s' "$1" | LC_ALL=C tr -d 'A-Za-z0-9._+,@/\200-\377-'; printf x)
  printf '%s' "${rest%x}"
}
# The characters unsafe_chars found, once each, named when invisible ("` ; space newline").
describe_chars() {
  local LC_ALL=C s=$1 seen='' out='' c d i
  for ((i = 0; i < ${#s}; i++)); do
    c=${s:i:1}
    [[ "$seen" == *"$c"* ]] && continue
    seen+=$c
    case "$c" in
      ' ') d=space ;;
      $'\n') d=newline ;;
      $'\t') d=tab ;;
      *) if [[ "$c" == [[:cntrl:]] ]]; then d=$(printf '%q' "$c"); else d=$c; fi ;;
    esac
    out+="${out:+ }$d"
  done
  printf '%s' "$out"
}
# A path for a message: shell-quoted when it holds anything unusual (a newline stays visible).
shown() {
  if [ -z "$(unsafe_chars "$1")" ]; then printf '%s' "$1"; else printf '%q' "$1"; fi
}
