#!/usr/bin/env bash
# Stage "ci": release build with warnings as errors, then the whole suite.
set -euo pipefail
source "$(dirname "$0")/ci-env.sh"
cd "$PMC_ROOT"
cmake --preset ci >/dev/null
cmake --build --preset ci -j "$PMC_JOBS"
log="$PMC_ROOT/build/ci/ctest-summary.log"
rc=0
ctest --preset ci -j "$PMC_JOBS" 2>&1 | tee "$log" || rc=$?
pmc_record_ctest ci "$log"
exit "$rc"
