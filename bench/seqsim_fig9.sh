#!/usr/bin/env bash
# Engine cost of whole scans, 8 coils, all default effects (never run by CI): wall, CPU, peak RSS,
# time nodes and the engine's stage times (wall/CPU), with the load average before and after.
#   bash bench/seqsim_fig9.sh                      # quick and fig9, stationary and fig9-moderate
#   bash bench/seqsim_fig9.sh PROTOCOL [MOTION]    # one run, e.g. fig9 fig9-moderate
set -euo pipefail
exe=${PMCSIM:-build/release/pmcsim}
out=${TMPDIR:-/tmp}/pmcsim_seqsim_bench.h5

run() {
  local protocol=$1 motion=$2 log
  log=$(mktemp)
  echo "== $protocol, motion $motion; load before: $(cut -d' ' -f1-3 /proc/loadavg)"
  /usr/bin/time -v "$exe" scan --protocol "$protocol" --coils 8 --effects all --motion "$motion" -o "$out" \
    >"$log" 2>&1 || { tail -3 "$log"; rm -f "$log"; return 1; }
  grep -E "^engine: (fine|stage)|^scan: protocol" "$log"
  awk -F': ' '/User time/{u=$2} /System time/{s=$2} /Elapsed/{w=$2} /Maximum resident/{r=$2}
    END{printf "wall %s  cpu user %s s + sys %s s  peak RSS %.2f GiB\n", w, u, s, r/1048576}' "$log"
  echo "   load after: $(cut -d' ' -f1-3 /proc/loadavg)"
  rm -f "$log" "$out"
}

if [ $# -ge 1 ]; then
  run "$1" "${2:-stationary}"
else
  for protocol in quick fig9; do
    for motion in stationary fig9-moderate; do run "$protocol" "$motion"; done
  done
fi
