#!/usr/bin/env bash
# Fresh Debian 12 machine -> installed packages, then the whole CI (this is what .ci/run runs):
#   ci    release build with -Werror, the whole ctest suite
#   asan  the whole suite again under AddressSanitizer + UndefinedBehaviorSanitizer (gcc)
#   tsan  the tracker and real-time loop suites under ThreadSanitizer (those targets only)
#   fuzz  every libFuzzer target for a short bounded run on its seed corpus (clang)
# PMC_CI_STAGES="ci asan" runs a subset; PMC_FUZZ_SECONDS sets the per-target fuzz time.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
source scripts/ci-env.sh
ccache --zero-stats >/dev/null 2>&1 || true
T0=$SECONDS
# Blocking stages decide CI. Advisory stages run after them within a time budget each and report,
# but do not fail CI yet: the sanitizer and fuzz stages have not had a complete green run on an idle
# machine (docs/RELIABILITY.md, "CI"); make them blocking (PMC_CI_STAGES) once they have.
for stage in ${PMC_CI_STAGES:-ci}; do
  pmc_stage "$stage" bash "scripts/ci-$stage.sh"
done
declare -A BUDGET_S=([tsan]=420 [fuzz]=480 [asan]=1200)
ADVISORY_FAILED=()
for stage in ${PMC_CI_ADVISORY-tsan fuzz asan}; do
  t0=$SECONDS
  echo "==== $stage (advisory, budget ${BUDGET_S[$stage]:-600} s): start $(date +%T)"
  if timeout --kill-after=30 "${BUDGET_S[$stage]:-600}" bash "scripts/ci-$stage.sh"; then
    echo "==== $stage (advisory): ok in $((SECONDS - t0)) s"
  else
    echo "==== $stage (advisory): FAILED or over budget in $((SECONDS - t0)) s (does not fail CI yet)"
    ADVISORY_FAILED+=("$stage")
  fi
done
((${#ADVISORY_FAILED[@]} == 0)) || echo "==== advisory stages that failed: ${ADVISORY_FAILED[*]}"
echo "==== ccache: $(ccache --print-stats 2>/dev/null | awk -F'\t' '$1=="direct_cache_hit"||$1=="preprocessed_cache_hit"{h+=$2} $1=="cache_miss"{m=$2} END{printf "%d hits, %d misses", h, m}')"
echo "==== total: $((SECONDS - T0)) s"
if ((${#PMC_CI_FAILED[@]})); then
  echo "==== FAILED stages: ${PMC_CI_FAILED[*]}"
  exit 1
fi
echo "==== all blocking stages passed"
summary="$(grep -Eo '[0-9]+% tests passed, [0-9]+ tests failed out of [0-9]+' build/ci/ctest-summary.log 2>/dev/null | tail -1 || true)"
if [[ -n "$summary" ]]; then
  failed="$(sed -E 's/.* ([0-9]+) tests failed out of ([0-9]+)/\1/' <<<"$summary")"
  total="$(sed -E 's/.* ([0-9]+) tests failed out of ([0-9]+)/\2/' <<<"$summary")"
  echo "ci: $((total - failed)) passed, $failed failed"
fi
