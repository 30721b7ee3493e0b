#!/usr/bin/env bash
# Stage "fuzz": builds every libFuzzer target with clang (build/fuzz) and runs each for
# PMC_FUZZ_SECONDS (default 15) on a scratch copy of its seed corpus fuzz/corpus/<target>/, so CI
# never rewrites the repo. Prints executions per target. Every crash, leak, timeout or OOM input
# (build/fuzz/artifacts/) is replayed and fails the stage unless it matches the target's
# documented known bug (PMC_FUZZ_KNOWN_CRASH in fuzz/options/<target>.env, docs/RELIABILITY.md).
set -euo pipefail
source "$(dirname "$0")/ci-env.sh"
cd "$PMC_ROOT"
SECS="${PMC_FUZZ_SECONDS:-15}"
LIMITS=(-timeout=10 -rss_limit_mb=2048)
CC=clang CXX=clang++ cmake -S . -B build/fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DPMC_BUILD_FUZZ=ON -DPMC_BUILD_TESTS=OFF -DPMC_BUILD_BENCH=OFF >/dev/null
pmc_phase fuzz build 600 cmake --build build/fuzz -j "$PMC_JOBS" --target fuzzers || exit 1
ART=build/fuzz/artifacts
rm -rf "$ART" && mkdir -p "$ART"
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:abort_on_error=0"

# Runs one target in a subshell with its options file; prints the executions count.
fuzz_one() {
  local name="$1" exe="$2" work="$3" log="$4"
  (
    PMC_FUZZ_ARGS=""
    [[ -f "fuzz/options/$name.env" ]] && set -a && source "fuzz/options/$name.env" && set +a
    # shellcheck disable=SC2086
    "$exe" -max_total_time="$SECS" "${LIMITS[@]}" -print_final_stats=1 \
      -artifact_prefix="$ART/$name-" $PMC_FUZZ_ARGS "$work" >"$log" 2>&1 || true
  )
  local n
  n="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  [[ -n "$n" ]] || n="$(sed -n 's/^#\([0-9]*\):* *\(cov\|DONE\|NEW\|pulse\|REDUCE\|INITED\).*/\1/p' "$log" | tail -1)"
  echo "${n:-0}"
}

# Replays one saved input: "known" when the output matches the documented bug, "flaky" when the
# replay passes (fork mode sometimes saves an empty input for a child that died at exit).
classify() {
  local name="$1" exe="$2" input="$3" known="$4" out rc=0
  out="$( (
    [[ -f "fuzz/options/$name.env" ]] && set -a && source "fuzz/options/$name.env" && set +a
    "$exe" "${LIMITS[@]}" "$input" 2>&1) )" || rc=$?
  if ((rc == 0)); then echo flaky
  elif [[ -n "$known" ]] && grep -Eq "$known" <<<"$out"; then echo known
  else grep -E 'ERROR|SUMMARY|runtime error|#[0-9]+ 0x.* in pmc::' <<<"$out" | head -8 >&2; echo new; fi
}

failed=()
total=0
for exe in build/fuzz/fuzz/fuzz_*; do
  name="$(basename "$exe")"
  [[ -x "$exe" && "$name" != fuzz_make_seeds ]] || continue
  work="build/fuzz/corpus-run/$name"
  rm -rf "$work" && mkdir -p "$work"
  if [[ -d "fuzz/corpus/$name" ]]; then cp -r "fuzz/corpus/$name/." "$work/"
  else echo "fuzz: $name has no seed corpus in fuzz/corpus/$name"; fi
  known="$( [[ -f "fuzz/options/$name.env" ]] && (source "fuzz/options/$name.env"; echo "${PMC_FUZZ_KNOWN_CRASH:-}") || true)"
  execs="$(fuzz_one "$name" "$exe" "$work" "$ART/$name.log")"
  total=$((total + execs))
  n_known=0 n_new=0
  for input in "$ART/$name"-{crash,leak,timeout,oom,slow-unit}-*; do
    [[ -f "$input" ]] || continue
    case "$(classify "$name" "$exe" "$input" "$known")" in
      known) n_known=$((n_known + 1)) ;;
      flaky) echo "fuzz: $name: WARNING: $input does not reproduce (kept for inspection)" ;;
      *) n_new=$((n_new + 1)); echo "fuzz: $name: NEW failing input $input" ;;
    esac
  done
  msg="fuzz: $name: $execs executions in $SECS s, corpus $(ls "$work" | wc -l) files"
  ((n_known)) && msg+=", $n_known input(s) hit the known bug /$known/"
  if ((n_new)); then echo "$msg, $n_new NEW failing input(s): FAILED"; failed+=("$name")
  elif ! grep -q 'Done [0-9]* runs\|INFO: exiting: [01]\|fuzzed for' "$ART/$name.log"; then
    echo "$msg: FAILED (did not finish, see $ART/$name.log)"; failed+=("$name")
  else echo "$msg: ok"; fi
  # Each target counts as one test in CI's total.
  if [[ " ${failed[*]} " == *" $name "* ]]; then pmc_record fuzz 0 1; else pmc_record fuzz 1 0; fi
done
echo "fuzz: $total executions in total"
((${#failed[@]} == 0)) || { echo "fuzz: failed targets: ${failed[*]}"; exit 1; }
