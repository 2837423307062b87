#!/usr/bin/env bash
# Lists the functions longer than a limit (default 80 lines, the code rule)
# in the given folders' sources, longest first: "lines file:line name".
# Uses Universal Ctags' start and end lines; lambdas are left out (they are
# counted in the function that holds them). A function whose reason to be
# long is written down still shows: the list is for reading, not a gate.
#   scripts/long-functions.sh [-n LIMIT] [DIR...]   (default: every library folder)
set -euo pipefail
cd "$(dirname "$0")/.."
limit=80
if [[ ${1:-} == -n ]]; then limit=$2; shift 2; fi
dirs=("$@")
[[ ${#dirs[@]} -gt 0 ]] || dirs=(base hal sim anatomy acquisition pipeline mesh daemon cli report)
command -v ctags >/dev/null || { echo "long-functions.sh: needs Universal Ctags (apt-get install universal-ctags)" >&2; exit 2; }
existing=()
for d in "${dirs[@]}"; do [[ -d $d ]] && existing+=("$d"); done
find "${existing[@]}" -name '*.cpp' -o -name '*.h' | sort |
  xargs ctags --fields=+ne --kinds-C++=f --extras=-q -o - 2>/dev/null |
  awk -F'\t' -v limit="$limit" '
    $1 ~ /^__anon/ { next }
    {
      line = ""; end = ""
      for (i = 4; i <= NF; ++i) {
        if ($i ~ /^line:/) line = substr($i, 6)
        if ($i ~ /^end:/) end = substr($i, 5)
      }
      if (line == "" || end == "") next
      n = end - line + 1
      if (n > limit) printf "%5d %s:%s %s\n", n, $2, line, $1
    }' | sort -rn
