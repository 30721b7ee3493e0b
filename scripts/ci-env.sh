# Sourced by scripts/run-tests.sh and the scripts/ci-*.sh stages: compiler cache and sanitizer
# runtime options, all from files in the repo so a developer reproduces CI exactly.
PMC_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PMC_ROOT
export PMC_JOBS="${PMC_JOBS:-$(nproc)}"

# ccache: BASEDIR turns absolute paths under the checkout into relative ones and NOHASHDIR keeps
# the working directory out of the hash (-g builds), so a fresh clone in another folder hits the
# cache of the previous one.
export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
export CCACHE_BASEDIR="$PMC_ROOT"
export CCACHE_NOHASHDIR=true
export CCACHE_MAXSIZE="${CCACHE_MAXSIZE:-8G}"

# Sanitizer runtimes (gcc's for the asan/tsan presets, clang's for the fuzzers). Third-party
# libraries are not instrumented; what they do that the sanitizers misread is suppressed in
# .ci/*.supp, each line with its reason.
SUPP="$PMC_ROOT/.ci"
export ASAN_OPTIONS="detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1:strict_init_order=1:halt_on_error=1:abort_on_error=0:print_summary=1"
export LSAN_OPTIONS="suppressions=$SUPP/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="suppressions=$SUPP/ubsan.supp:print_stacktrace=1:halt_on_error=1:print_summary=1"
export TSAN_OPTIONS="suppressions=$SUPP/tsan.supp:halt_on_error=1:second_deadlock_stack=1:print_suppressions=0"
export ASAN_SYMBOLIZER_PATH="${ASAN_SYMBOLIZER_PATH:-$(command -v llvm-symbolizer || true)}"

# Per-stage test counts ("passed failed skipped" lines, one per ctest or fuzz run), summed by
# run-tests.sh; the skipped tests and their reasons are listed in PMC_CI_RESULTS/skipped-STAGE.
export PMC_CI_RESULTS="${PMC_CI_RESULTS:-$PMC_ROOT/build/ci-results}"
mkdir -p "$PMC_CI_RESULTS"

# pmc_record STAGE PASSED FAILED [SKIPPED]: appends one count line for the stage.
pmc_record() { echo "$2 $3 ${4:-0}" >>"$PMC_CI_RESULTS/$1"; }

# pmc_record_ctest STAGE JUNIT: the counts of one `ctest --output-junit JUNIT` run (skipped tests
# are counted as skipped, never as passed; scripts/ctest-counts.py), each skipped test with its
# reason appended to skipped-STAGE. A run that wrote no JUnit file (it crashed or was killed)
# records nothing: the stage has failed, and run-tests.sh counts that as one failure.
pmc_record_ctest() {
  [[ -s "$2" ]] || return 0
  local counts
  counts="$(python3 "$PMC_ROOT/scripts/ctest-counts.py" "$2" --stage "$1" 2>>"$PMC_CI_RESULTS/skipped-$1")"
  pmc_record "$1" $counts
}

# pmc_record_excluded STAGE DIR CTEST_SELECTION REASON: counts the tests of the ctest folder DIR
# that the selection (e.g. -R REGEX or -L LABEL) matches as skipped in STAGE, with REASON: tests a
# stage leaves out by design are reported, not silently absent.
pmc_record_excluded() {
  local stage="$1" dir="$2" reason="${*: -1}" n names
  local sel=("${@:3:$#-3}")
  names="$(ctest --test-dir "$dir" -N "${sel[@]}" 2>/dev/null | sed -n 's/^ *Test *#[0-9]*: //p')"
  n="$(grep -c . <<<"$names" || true)"
  ((n > 0)) || return 0
  while read -r t; do echo "$stage: skipped $t: $reason" >>"$PMC_CI_RESULTS/skipped-$stage"; done <<<"$names"
  pmc_record "$stage" 0 0 "$n"
}

# pmc_stage_counts STAGE: "passed failed skipped" summed over the stage's records (0 0 0 when none).
pmc_stage_counts() {
  [[ -f "$PMC_CI_RESULTS/$1" ]] || { echo "0 0 0"; return 0; }
  awk '{p += $1; f += $2; s += $3} END {printf "%d %d %d\n", p, f, s}' "$PMC_CI_RESULTS/$1"
}

# Time budgets. run-tests.sh sets PMC_CI_DEADLINE (epoch seconds): no phase runs past it, so CI as a
# whole stays under its hard limit whatever a stage does. Within a stage, the build and the tests are
# budgeted separately (pmc_phase), each sized from a measured cold run with a margin
# (docs/RELIABILITY.md, "CI shape"); PMC_CI_BUDGET_<stage>_<phase>=S overrides one budget.
#
# pmc_phase STAGE PHASE BUDGET [--log FILE] CMD...: runs CMD under `timeout` for at most BUDGET seconds
# and at most until the deadline; prints "==== STAGE PHASE: ok|FAILED|OVER BUDGET in N s (budget B s)"
# and returns CMD's status (124 when over budget). With --log, CMD's output is also written to FILE.
pmc_phase() {
  local stage="$1" phase="$2" budget="$3" log=""
  shift 3
  if [[ "${1:-}" == --log ]]; then log="$2"; shift 2; fi
  local var="PMC_CI_BUDGET_${stage}_${phase}"
  budget="${!var:-$budget}"
  local cap="$budget" why="budget"
  if [[ -n "${PMC_CI_DEADLINE:-}" ]]; then
    local left=$((PMC_CI_DEADLINE - $(date +%s)))
    if ((left < budget)); then cap=$left why="left before CI's deadline"; fi
  fi
  if ((cap <= 0)); then
    echo "==== $stage $phase: OVER BUDGET, not started: CI's overall deadline has passed"
    return 124
  fi
  local t0=$SECONDS rc=0
  if [[ -n "$log" ]]; then
    set -o pipefail
    timeout --kill-after=20 "$cap" "$@" 2>&1 | tee "$log" || rc=$?
  else
    timeout --kill-after=20 "$cap" "$@" || rc=$?
  fi
  local took=$((SECONDS - t0))
  if ((rc == 0)); then echo "==== $stage $phase: ok in $took s ($why $cap s)"
  elif ((rc == 124 || rc == 137)); then
    echo "==== $stage $phase: OVER BUDGET in $took s ($why $cap s)"; rc=124
  else echo "==== $stage $phase: FAILED (exit $rc) in $took s ($why $cap s)"; fi
  return "$rc"
}

# Prints "==== name: ..." around a stage and records failures in PMC_CI_FAILED.
PMC_CI_FAILED=()
pmc_stage() {
  local name="$1"; shift
  local t0=$SECONDS
  echo "==== $name: start $(date +%T)"
  if "$@"; then
    echo "==== $name: ok in $((SECONDS - t0)) s"
  else
    echo "==== $name: FAILED in $((SECONDS - t0)) s"
    PMC_CI_FAILED+=("$name")
  fi
}
