#!/usr/bin/env bash
# Full fig9 scan, 8 coils, all default effects, wall time and peak RSS (never run by CI).
#   bash bench/seqsim_fig9.sh [MOTION]   (default stationary; e.g. fig9-moderate for continuous motion)
set -euo pipefail
exe=${PMCSIM:-build/release/pmcsim}
motion=${1:-stationary}
/usr/bin/time -v "$exe" scan --protocol fig9 --coils 8 --effects all --motion "$motion" \
  -o /tmp/pmcsim_fig9_bench.h5 2>&1 | grep -E "^engine|^scan|Elapsed|Maximum resident|User time|System time"
