#!/usr/bin/env bash
# Stage "ci": release build with warnings as errors, then the whole suite.
set -euo pipefail
source "$(dirname "$0")/ci-env.sh"
cd "$PMC_ROOT"
cmake --preset ci >/dev/null
cmake --build --preset ci -j "$PMC_JOBS"
ctest --preset ci -j "$PMC_JOBS" 2>&1 | tee "$PMC_ROOT/build/ci/ctest-summary.log"
exit "${PIPESTATUS[0]}"
