#!/usr/bin/env bash
# Instructions per filter update by callgrind: (Ir(11000) − Ir(1000)) / 10000.
# usage: bench/firmware_callgrind.sh [build/release/bench_firmware_callgrind]
set -euo pipefail
exe="${1:-build/release/bench/bench_firmware_callgrind}"
ir() {
  local log
  log=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null "$exe" "$1" 2>&1) || { echo "$log" >&2; exit 1; }
  sed -n 's/.*Collected : \([0-9]*\).*/\1/p' <<<"$log"
}
a=$(ir 1000); b=$(ir 11000)
echo "instructions_per_update=$(( (b - a) / 10000 )) (Ir 1000 updates: $a, 11000 updates: $b)"
