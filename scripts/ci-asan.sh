#!/usr/bin/env bash
# Stage "asan": every target and the whole suite under ASan + UBSan (preset asan, gcc).
# Runtime options and suppressions come from scripts/ci-env.sh and .ci/*.supp.
set -euo pipefail
source "$(dirname "$0")/ci-env.sh"
cd "$PMC_ROOT"
cmake --preset asan >/dev/null
cmake --build --preset asan -j "$PMC_JOBS"
ctest --preset asan -j "$PMC_JOBS" --timeout 900
