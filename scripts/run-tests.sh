#!/usr/bin/env bash
# Fresh Debian 12 machine -> installed packages, then the whole CI (this is what .ci/run runs).
# Every phase of a stage (its build, its tests) runs under its own time budget, and the whole run under
# an overall deadline (PMC_CI_DEADLINE_S, default 5100 s = 85 min, under CI's 90-minute hard limit):
# a hang fails its phase, it never stalls CI (docs/RELIABILITY.md, "CI shape"). All four stages are
# blocking by default:
#   ci    source checks, release build with -Werror, clang-tidy, the whole ctest suite
#   asan  the suite again under AddressSanitizer + UndefinedBehaviorSanitizer (gcc), but label e2e
#   tsan  the threaded suites under ThreadSanitizer (those targets only), but label e2e
#   fuzz  every libFuzzer target for a short bounded run on its seed corpus (clang)
# PMC_CI_STAGES="ci asan" sets the blocking stages, PMC_CI_ADVISORY="asan" runs stages that only report;
# PMC_FUZZ_TOTAL_SECONDS sets the fuzz time all targets share (default 90 s);
# PMC_CI_BUDGET_<stage>_<phase>=S overrides one phase's budget (phases: build, test; ci also tidy).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
source scripts/ci-env.sh
ccache --zero-stats >/dev/null 2>&1 || true
T0=$SECONDS
# The overall deadline, in epoch seconds; every phase stops at it (pmc_phase, scripts/ci-env.sh).
export PMC_CI_DEADLINE=$(($(date +%s) + ${PMC_CI_DEADLINE_S:-5100} - SECONDS))
rm -rf "$PMC_CI_RESULTS" && mkdir -p "$PMC_CI_RESULTS"
STAGES=(${PMC_CI_STAGES:-ci tsan fuzz asan})
# Advisory stages (none by default) run after the blocking ones, within their budget, and report
# without failing CI.
ADVISORY=(${PMC_CI_ADVISORY-})
run_stage() {
  local stage="$1" left
  left=$((PMC_CI_DEADLINE - $(date +%s) + 30))
  if ((left <= 30)); then
    echo "==== $stage: FAILED, not started: CI's overall deadline has passed"
    PMC_CI_FAILED+=("$stage")
    return 0
  fi
  # The stage's own phases keep to their budgets; this outer guard is only the overall deadline.
  pmc_stage "$stage" timeout --kill-after=20 "$left" bash "scripts/ci-$stage.sh"
  return 0
}
for stage in "${STAGES[@]}"; do run_stage "$stage"; done
BLOCKING_FAILED=("${PMC_CI_FAILED[@]}")
for stage in "${ADVISORY[@]}"; do run_stage "$stage"; done
PMC_CI_FAILED=("${BLOCKING_FAILED[@]}")
echo "==== ccache: $(ccache --print-stats 2>/dev/null | awk -F'\t' '$1=="direct_cache_hit"||$1=="preprocessed_cache_hit"{h+=$2} $1=="cache_miss"{m=$2} END{printf "%d hits, %d misses", h, m}')"
echo "==== total: $((SECONDS - T0)) s"
# One line per stage, then the total over every stage that ran. A stage that failed without a
# failing test (build error, over budget, crash) counts as one failed test, so it is never hidden.
# Skipped tests (GTEST_SKIP, or left out of a stage by design) are counted as skipped, never as
# passed, and listed with their reasons.
passed=0 failed=0 skipped=0
for stage in "${STAGES[@]}" "${ADVISORY[@]}"; do
  [[ -s "$PMC_CI_RESULTS/skipped-$stage" ]] || continue
  echo "==== skipped in stage $stage:"
  sed 's/^/  /' "$PMC_CI_RESULTS/skipped-$stage"
done
for stage in "${STAGES[@]}"; do
  read -r p f s < <(pmc_stage_counts "$stage")
  if [[ " ${PMC_CI_FAILED[*]} " == *" $stage "* ]] && ((f == 0)); then f=1; fi
  echo "ci[$stage]: $p passed, $f failed, $s skipped"
  passed=$((passed + p)) failed=$((failed + f)) skipped=$((skipped + s))
done
for stage in "${ADVISORY[@]}"; do
  read -r p f s < <(pmc_stage_counts "$stage")
  echo "advisory[$stage]: $p passed, $f failed, $s skipped (not counted, does not fail CI)"
done
if ((${#PMC_CI_FAILED[@]})); then echo "==== FAILED stages: ${PMC_CI_FAILED[*]}"; else echo "==== all blocking stages passed"; fi
for f in "$PMC_CI_RESULTS"/checks-*; do
  if [[ -s "$f" ]]; then echo "==== FAILED checks in stage ${f##*/checks-}: $(cat "$f")"; fi
done
echo "ci: $passed passed, $failed failed, $skipped skipped"
((${#PMC_CI_FAILED[@]} == 0))
