#!/usr/bin/env bash
# Fresh Debian 12 machine -> installed packages, then the whole CI (this is what .ci/run runs).
# Every stage runs under its own time budget (a hang fails the stage, it never stalls CI); the
# budgets are hang guards sized for a cold ccache; a warm run takes about 13 minutes
# (docs/RELIABILITY.md, "CI wall time"). All four stages are blocking by default:
#   ci    release build with -Werror, the whole ctest suite
#   asan  the whole suite again under AddressSanitizer + UndefinedBehaviorSanitizer (gcc)
#   tsan  the tracker and real-time loop suites under ThreadSanitizer (those targets only)
#   fuzz  every libFuzzer target for a short bounded run on its seed corpus (clang)
# PMC_CI_STAGES="ci asan" sets the blocking stages, PMC_CI_ADVISORY="asan" runs stages that only report;
# PMC_FUZZ_SECONDS sets the per-target fuzz time;
# PMC_CI_BUDGET_<stage>=S overrides a stage's budget in seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
source scripts/ci-env.sh
ccache --zero-stats >/dev/null 2>&1 || true
T0=$SECONDS
# Budgets guard against hangs; they are sized for a cold ccache (a warm run on the idle machine took
# ci 146 s, tsan 29 s, fuzz 115 s, asan 493 s), so that a first run on a new machine is not stopped.
# The ci stage's includes clang-tidy with an empty result cache (about 1200 CPU-s over the 101 TUs).
declare -A BUDGET_S=([ci]=2100 [tsan]=600 [fuzz]=600 [asan]=1500)
rm -rf "$PMC_CI_RESULTS" && mkdir -p "$PMC_CI_RESULTS"
STAGES=(${PMC_CI_STAGES:-ci tsan fuzz asan})
# Advisory stages (none by default) run after the blocking ones, within their budget, and report
# without failing CI.
ADVISORY=(${PMC_CI_ADVISORY-})
run_stage() {
  local stage="$1" var="PMC_CI_BUDGET_$1" budget
  budget="${!var:-${BUDGET_S[$stage]:-600}}"
  pmc_stage "$stage" timeout --kill-after=20 "$budget" bash "scripts/ci-$stage.sh"
  [[ " ${PMC_CI_FAILED[*]} " == *" $stage "* ]] && echo "==== $stage: (budget was $budget s)"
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
passed=0 failed=0
for stage in "${STAGES[@]}"; do
  read -r p f < <(pmc_stage_counts "$stage")
  if [[ " ${PMC_CI_FAILED[*]} " == *" $stage "* ]] && ((f == 0)); then f=1; fi
  echo "ci[$stage]: $p passed, $f failed"
  passed=$((passed + p)) failed=$((failed + f))
done
for stage in "${ADVISORY[@]}"; do
  read -r p f < <(pmc_stage_counts "$stage")
  echo "advisory[$stage]: $p passed, $f failed (not counted, does not fail CI)"
done
if ((${#PMC_CI_FAILED[@]})); then echo "==== FAILED stages: ${PMC_CI_FAILED[*]}"; else echo "==== all blocking stages passed"; fi
for f in "$PMC_CI_RESULTS"/checks-*; do
  if [[ -s "$f" ]]; then echo "==== FAILED checks in stage ${f##*/checks-}: $(cat "$f")"; fi
done
echo "ci: $passed passed, $failed failed"
((${#PMC_CI_FAILED[@]} == 0))
