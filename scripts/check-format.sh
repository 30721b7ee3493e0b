#!/usr/bin/env bash
# Format and naming checks over the tracked sources (the ci stage runs this; so can anyone):
#   - every tracked C++ file (*.cpp, *.hpp, *.h; fuzz/corpus excluded) is as clang-format leaves it
#     under .clang-format. The version is pinned to 14, Debian 12's (scripts/install-deps.sh):
#     other versions format some constructs differently, so their verdict is not this check's.
#   - test sources follow one naming pattern, *_test.cpp: no tests/**/test_*.cpp.
# Prints each offending file and a one-line verdict; exit 1 on a finding, 2 when clang-format 14
# is missing. Fix formatting with: clang-format -i FILE...
set -euo pipefail
cd "$(dirname "$0")/.."

fmt=""
for c in clang-format-14 clang-format; do
  if command -v "$c" >/dev/null && "$c" --version | grep -q 'version 14\.'; then fmt="$c"; break; fi
done
if [[ -z "$fmt" ]]; then
  echo "check-format: clang-format 14 not found (bash scripts/install-deps.sh installs it)" >&2
  exit 2
fi

rc=0
mapfile -t files < <(git ls-files -- '*.cpp' '*.hpp' '*.h' ':!:fuzz/corpus/**')
# Two processes at a time, 40 files each (--dry-run --Werror reports each difference as
# "FILE:LINE:COL: error: code should be clang-formatted"); only the file names are kept.
out="$(printf '%s\0' "${files[@]}" | xargs -0 -n 40 -P 2 "$fmt" --dry-run --Werror --style=file 2>&1)" ||
  xrc=$?
mapfile -t unformatted < <(sed -n \
  's/^\(.*\):[0-9]*:[0-9]*: error: code should be clang-formatted.*/\1/p' <<<"$out" | sort -u)
if ((${xrc:-0} != 0 && ${#unformatted[@]} == 0)); then
  printf '%s\n' "$out"
  echo "check-format: $fmt failed (exit $xrc) without naming an unformatted file"
  exit 1
fi
for f in "${unformatted[@]}"; do echo "check-format: not clang-formatted: $f"; done
if ((${#unformatted[@]})); then
  echo "check-format: ${#unformatted[@]} of ${#files[@]} files differ from clang-format 14" \
    "(fix: $fmt -i FILE...)"
  rc=1
fi

mapfile -t misnamed < <(git ls-files -- tests | grep -E '(^|/)test_[^/]*\.cpp$' || true)
for f in "${misnamed[@]}"; do echo "check-format: test file not named *_test.cpp: $f"; done
if ((${#misnamed[@]})); then
  echo "check-format: ${#misnamed[@]} test files named test_*.cpp (the pattern is *_test.cpp)"
  rc=1
fi

((rc == 0)) && echo "check-format: ${#files[@]} files clang-formatted, test names ok"
exit "$rc"
