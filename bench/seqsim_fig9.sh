#!/usr/bin/env bash
# Engine cost of whole scans, 8 coils, all default effects (never run by CI): wall, CPU, peak RSS,
# time nodes and the engine's stage times (wall/CPU), with the load average before and after.
#   bash bench/seqsim_fig9.sh                                # quick and fig9, stationary and fig9-moderate
#   bash bench/seqsim_fig9.sh PROTOCOL [MOTION [CORRECTION]] # one run, e.g. fig9 fig9-moderate none
# MAX_NODES=N stops the scan (SIGINT: the engine's cancel between nodes) once node N is done, for
# runs too long to finish: the stage times then cover N nodes (per-node CPU = stage CPU / N).
# PMCSIM=path selects the binary (default build/release/pmcsim); SCAN_ARGS adds arguments to every
# scan, e.g. SCAN_ARGS="--fft-table fft_table.csv" (lengths from bench_fft_sizes' table); EFFECTS
# replaces `all`, e.g. the cost of spin history:
#   EFFECTS=coils,b0,b1,slab,noise,t2star bash bench/seqsim_fig9.sh fig9 fig9-moderate truth
set -euo pipefail
exe=${PMCSIM:-build/release/pmcsim}
out=${TMPDIR:-/tmp}/pmcsim_seqsim_bench_$$.h5

run() {
  local protocol=$1 motion=$2 correction=$3 log pid
  log=$(mktemp)
  echo "== $protocol, motion $motion, correction $correction; load before: $(cut -d' ' -f1-3 /proc/loadavg)"
  /usr/bin/time -v "$exe" scan --protocol "$protocol" --coils 8 --effects "${EFFECTS:-all}" --motion "$motion" \
    --correction "$correction" -o "$out" ${SCAN_ARGS:-} >"$log" 2>&1 &
  pid=$!
  if [ -n "${MAX_NODES:-}" ]; then
    while kill -0 "$pid" 2>/dev/null; do
      if grep -q "engine: node ${MAX_NODES}/" "$log"; then
        kill -INT $(pgrep -P "$pid") || true  # the pmcsim child of this run's `time` only
        break
      fi
      sleep 1
    done
  fi
  wait "$pid" || true
  grep -E "^engine: (fine|stage)|^scan: protocol|interrupted" "$log" || tail -3 "$log"
  grep -E "^engine: node" "$log" | tail -1 || true
  awk -F': ' '/User time/{u=$2} /System time/{s=$2} /Elapsed/{w=$2} /Maximum resident/{r=$2}
    END{printf "wall %s  cpu user %s s + sys %s s  peak RSS %.2f GiB\n", w, u, s, r/1048576}' "$log"
  echo "   load after: $(cut -d' ' -f1-3 /proc/loadavg)"
  rm -f "$log" "$out" "$out.partial"
}

if [ $# -ge 1 ]; then
  run "$1" "${2:-stationary}" "${3:-truth}"
else
  for protocol in quick fig9; do
    for motion in stationary fig9-moderate; do run "$protocol" "$motion" truth; done
  done
fi
