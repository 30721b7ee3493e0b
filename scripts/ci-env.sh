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

# Per-stage test counts ("passed failed" lines, one per ctest or fuzz run), summed by run-tests.sh.
export PMC_CI_RESULTS="${PMC_CI_RESULTS:-$PMC_ROOT/build/ci-results}"
mkdir -p "$PMC_CI_RESULTS"

# pmc_record STAGE PASSED FAILED: appends one count line for the stage.
pmc_record() { echo "$2 $3" >>"$PMC_CI_RESULTS/$1"; }

# pmc_record_ctest STAGE LOG: the counts of ctest's "N% tests passed, F tests failed out of T".
pmc_record_ctest() {
  local line f t
  line="$(grep -Eo '[0-9]+ tests failed out of [0-9]+' "$2" | tail -1 || true)"
  [[ -n "$line" ]] || return 0
  read -r f _ _ _ _ t <<<"$line"
  pmc_record "$1" $((t - f)) "$f"
}

# pmc_stage_counts STAGE: "passed failed" summed over the stage's records (0 0 when none).
pmc_stage_counts() {
  [[ -f "$PMC_CI_RESULTS/$1" ]] || { echo "0 0"; return 0; }
  awk '{p += $1; f += $2} END {printf "%d %d\n", p, f}' "$PMC_CI_RESULTS/$1"
}

# Prints "== name: Ns" around a command and records failures in PMC_CI_FAILED.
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
