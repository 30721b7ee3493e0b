#!/usr/bin/env bash
# Real-time closed loop with three processes (device → pty → tracker ← scan), never run by CI:
# TR-grid drift, misses per scan, err_rms_deg and the fitted delay; then the virtual loop's cost
# against the engine alone on the same motion (--correction tracker vs --correction truth).
#   bash bench/realtime_fig9.sh [PROTOCOL] [MOTION] [EFFECTS]   (default fig9 fig9-moderate none)
#   REPEAT=N: N alternated virtual runs of each correction, medians compared.
# RT_PRIO=N runs the three real-time processes under SCHED_FIFO priority N (chrt; needs CAP_SYS_NICE),
# which shields them from a loaded machine as a scanner host's real-time setup would.
# The loop's figures do not depend on the physics (the engine runs after the TR loop), so the
# real-time run uses --effects none by default; the virtual ratio uses the same EFFECTS.
set -euo pipefail
exe=$(readlink -f "${PMCSIM:-build/release/pmcsim}")
protocol=${1:-fig9}
motion=${2:-fig9-moderate}
effects=${3:-none}
seed=${SEED:-1}
rt=()
[[ -n "${RT_PRIO:-}" ]] && rt=(chrt -f "$RT_PRIO")
case "$protocol" in
  fig9) dur=54.72 ;;  # 228 × 32 lines × 7.5 ms
  quick) dur=7.68 ;;  # 64 × 16 lines × 7.5 ms
  *) echo "protocol must be fig9 or quick" >&2; exit 2 ;;
esac
work=$(mktemp -d /tmp/pmc_rt_bench_XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

wait_for() {  # FILE PREFIX: the first line of FILE starting with PREFIX, within 60 s
  for _ in $(seq 600); do
    if grep -q "^$2" "$1" 2>/dev/null; then grep -m1 "^$2" "$1" | cut -d= -f2; return; fi
    sleep 0.1
  done
  echo "timed out waiting for $2 in $1" >&2; exit 1
}

"${rt[@]}" "$exe" device --pty --pty-link "$work/imu" --realtime --motion "$motion" --duration-s "$dur" --packet extended \
  --seed "$seed" >"$work/device.out" 2>"$work/device.err" &
pids+=($!)
epoch=$(wait_for "$work/device.out" epoch_unix_s=)
"${rt[@]}" "$exe" tracker --serial "$work/imu" --packet extended >"$work/tracker.out" 2>"$work/tracker.err" &
pids+=($!)
endpoint=$(wait_for "$work/tracker.out" listening=)
echo "== real time${RT_PRIO:+ (SCHED_FIFO $RT_PRIO)}: $protocol, motion $motion, device epoch $epoch, tracker $endpoint, load $(cut -d' ' -f1-3 /proc/loadavg)"
"${rt[@]}" "$exe" scan --protocol "$protocol" --clock realtime --correction tracker --tracker "$endpoint" --epoch-unix-s "$epoch" \
  --motion "$motion" --seed "$seed" --effects "$effects" --coils 1 --log "$work/scan.csv" -o "$work/rt.h5" \
  >"$work/scan.out" 2>"$work/scan.err" &
scan_pid=$!
pids+=($scan_pid)
if [[ -n "${RT_PRIO:-}" ]]; then  # the physics after the TR loop goes back to normal priority
  while kill -0 "$scan_pid" 2>/dev/null && ! grep -q "^engine:" "$work/scan.err" 2>/dev/null; do sleep 0.2; done
  chrt -o -a -p 0 "$scan_pid" >/dev/null 2>&1 || true
fi
wait "$scan_pid"
grep -E "^realtime:" "$work/scan.out"
tail -1 "$work/scan.out"
awk -F, '!/^#/ && NR > 1 { n++; m += $14; if ($13 == "OK") ok++ }
         END { printf "rows=%d misses=%d ok=%d misses_per_7296=%.2f\n", n, m, ok, m * 7296 / n }' "$work/scan.csv"

echo "== virtual: $protocol, motion $motion, effects $effects (end to end, one run each, load $(cut -d' ' -f1-3 /proc/loadavg))"
t_run() {  # wall seconds of one scan with the given correction
  local s e
  s=$(date +%s.%N)
  "$exe" scan --protocol "$protocol" --motion "$motion" --seed "$seed" --effects "$effects" --coils 1 \
    --correction "$1" -o "$work/v_$1.h5" >"$work/v_$1.out" 2>"$work/v_$1.err"
  e=$(date +%s.%N)
  echo "$e - $s" | bc -l
}
median() { sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
truth_s=() tracker_s=()
for _ in $(seq "${REPEAT:-1}"); do  # alternated, so slow phases of the machine hit both alike
  truth_s+=("$(t_run truth)")
  tracker_s+=("$(t_run tracker)")
done
t_truth=$(printf "%s\n" "${truth_s[@]}" | median)
t_tracker=$(printf "%s\n" "${tracker_s[@]}" | median)
echo "truth runs: ${truth_s[*]}; tracker runs: ${tracker_s[*]}"
printf "median of %d: truth (engine alone) %.2f s, tracker (virtual loop + engine) %.2f s, ratio %.3f (target <= 1.2)\n" \
  "${REPEAT:-1}" "$t_truth" "$t_tracker" "$(echo "$t_tracker / $t_truth" | bc -l)"
tail -1 "$work/v_tracker.out"
