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
for stage in ${PMC_CI_STAGES:-ci asan tsan fuzz}; do
  pmc_stage "$stage" bash "scripts/ci-$stage.sh"
done
echo "==== ccache: $(ccache --print-stats 2>/dev/null | awk -F'\t' '$1=="direct_cache_hit"||$1=="preprocessed_cache_hit"{h+=$2} $1=="cache_miss"{m=$2} END{printf "%d hits, %d misses", h, m}')"
echo "==== total: $((SECONDS - T0)) s"
if ((${#PMC_CI_FAILED[@]})); then
  echo "==== FAILED stages: ${PMC_CI_FAILED[*]}"
  exit 1
fi
echo "==== all stages passed"
