#!/usr/bin/env bash
# Stage "ci": the source checks, the release build with warnings as errors, the whole suite, then
# the full-size acceptance on a subset (phase fullsize).
# Checks (each can be run alone; a failing one fails the stage, after the suite has run):
#   format  scripts/check-format.sh       clang-format 14 over every tracked C++ file; test names
#   deps    scripts/check-deps.py         link closures against docs/ARCHITECTURE.md's table
#   links   scripts/check-doc-links.py    every file and section the docs and comments cite exists
#   tidy    scripts/clang-tidy-cached.py  clang-tidy (.clang-tidy) over the library and CLI sources
set -euo pipefail
source "$(dirname "$0")/ci-env.sh"
cd "$PMC_ROOT"
failed_checks=()
# run_check NAME COMMAND...: one "==== ci check NAME: ok|FAILED in N s" line.
run_check() {
  local name="$1" t0=$SECONDS
  shift
  if "$@"; then
    echo "==== ci check $name: ok in $((SECONDS - t0)) s"
  else
    echo "==== ci check $name: FAILED in $((SECONDS - t0)) s ($*)"
    failed_checks+=("$name")
  fi
}
run_check format bash scripts/check-format.sh
run_check links python3 scripts/check-doc-links.py
# The link graph for the dependency check is written by the configure step the build needs anyway.
mkdir -p build/ci/graph
cmake --preset ci --graphviz=build/ci/graph/deps.dot >/dev/null
run_check deps python3 scripts/check-deps.py --dot build/ci/graph/deps.dot
rc=0
pmc_phase ci build 1800 cmake --build --preset ci -j "$PMC_JOBS" || exit 1
run_check tidy pmc_phase ci tidy 1800 python3 scripts/clang-tidy-cached.py -p build/ci -j "$PMC_JOBS"
junit="$PMC_ROOT/build/ci/ctest.xml"
rm -f "$junit"
# FullSize.* read a finished full-size run: they run in the fullsize phase below, not here.
pmc_phase ci test 1200 --log "$PMC_ROOT/build/ci/ctest-summary.log" \
  ctest --preset ci -j "$PMC_JOBS" -E '^FullSize\.' --output-junit "$junit" || rc=$?
pmc_record_ctest ci "$junit"
# The full-size acceptance once, on a subset: `reproduce all` at full size for Fig 8 test 3 and
# Fig 9 mild (the loop measured over 1024 TRs; the ablation and its compliance sweep run whole), then the
# FullSize.* tests on its files (docs/reproduce.md, "Results at full size"). Measured: 343 and 360 s wall,
# 275 and 310 CPU-s, 3.9 GB (2 cores shared, load 5–9; docs/performance.md, area ci); budget
# ≥ 2× the slower.
full_dir="$PMC_ROOT/build/ci/reproduce-fullsize"
full_junit="$PMC_ROOT/build/ci/ctest-fullsize.xml"
rm -rf "$full_dir" "$full_junit"
export PMC_FULL_DIR="$full_dir" PMC_FULL_JUNIT="$full_junit"
pmc_phase ci fullsize 780 bash -c '
  build/ci/pmcsim reproduce all --levels mild --tests 3 --loop-trs 1024 --out "$PMC_FULL_DIR" \
    >"$PMC_FULL_DIR.log" 2>&1 || { tail -n 30 "$PMC_FULL_DIR.log"; exit 1; }
  PMC_REPRODUCE_DIR="$PMC_FULL_DIR" ctest --preset ci -R "^FullSize\." --output-junit "$PMC_FULL_JUNIT"
' || rc=$?
pmc_record_ctest ci "$full_junit"
if ((${#failed_checks[@]})); then
  echo "${failed_checks[*]}" >"$PMC_CI_RESULTS/checks-ci"
  echo "==== ci: FAILED checks: ${failed_checks[*]}"
  rc=1
fi
exit "$rc"
