#!/usr/bin/env bash
# Stage "ci": release build with warnings as errors, then the whole suite.
set -euo pipefail
source "$(dirname "$0")/ci-env.sh"
cd "$PMC_ROOT"
cmake --preset ci >/dev/null
cmake --build --preset ci -j "$PMC_JOBS"
ctest --preset ci -j "$PMC_JOBS"
