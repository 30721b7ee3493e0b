#!/usr/bin/env bash
# Records the virtual clock's query-delay distribution (data/query_delay_us.csv) on a real socket:
# `pmcsim device --pty --realtime` → pty → `pmcsim tracker` (ingesting 300 packets/s, as during a
# scan) ← `pmcsim query --count N --interval-ms 7.5 --record-delays FILE`, one query per TR on an
# absolute grid as the TR loop sends them; each row is one round trip (request sent → reply read).
#   bash bench/record_query_delays.sh [FILE] [N]   (default data/query_delay_us.csv 20000)
# Rebuild afterwards: the file is compiled into pmc::loop (docs/realtime.md, "Query delays").
set -euo pipefail
exe=$(readlink -f "${PMCSIM:-build/release/pmcsim}")
file=${1:-data/query_delay_us.csv}
n=${2:-20000}
dur=$(echo "$n * 0.0075 + 20" | bc -l)
work=$(mktemp -d /tmp/pmc_delays_XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
wait_for() {  # FILE PREFIX: the value of the first line of FILE starting with PREFIX, within 60 s
  for _ in $(seq 600); do
    if grep -q "^$2" "$1" 2>/dev/null; then grep -m1 "^$2" "$1" | cut -d= -f2; return; fi
    sleep 0.1
  done
  echo "timed out waiting for $2 in $1" >&2; exit 1
}
"$exe" device --pty --pty-link "$work/imu" --realtime --duration-s "$dur" --pre-roll-s 1 --packet extended \
  >"$work/device.out" 2>"$work/device.err" &
pids+=($!)
wait_for "$work/device.out" epoch_unix_s= >/dev/null
"$exe" tracker --serial "$work/imu" --packet extended >"$work/tracker.out" 2>"$work/tracker.err" &
pids+=($!)
endpoint=$(wait_for "$work/tracker.out" listening=)
sleep 2  # packets flowing
load=$(cut -d' ' -f1-3 /proc/loadavg)
echo "recording $n round trips to $file (load $load)"
"$exe" query "$endpoint" --count "$n" --interval-ms 7.5 --record-delays "$file"
sed -i "2a # host: $(nproc) cores, load average $load at the start (bench/record_query_delays.sh)" "$file"
