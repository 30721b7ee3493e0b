#!/usr/bin/env bash
# Stage "fuzz": builds every libFuzzer target with clang (build/fuzz), replays every input kept in
# fuzz/known-crashes/<target>/ through it, then runs each target on a scratch copy of its seed
# corpus fuzz/corpus/<target>/ (CI never rewrites the repo). The targets share one fixed total time,
# PMC_FUZZ_TOTAL_SECONDS (default 90), split equally. Prints executions per target. No crash is
# excused: a replayed input that fails, or any crash, leak, timeout or OOM input the run saves
# (build/fuzz/artifacts/), fails the stage (docs/RELIABILITY.md, "Fuzzing").
set -euo pipefail
source "$(dirname "$0")/ci-env.sh"
cd "$PMC_ROOT"
TOTAL="${PMC_FUZZ_TOTAL_SECONDS:-90}"
LIMITS=(-timeout=10 -rss_limit_mb=2048)
CC=clang CXX=clang++ cmake -S . -B build/fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DPMC_BUILD_FUZZ=ON -DPMC_BUILD_TESTS=OFF -DPMC_BUILD_BENCH=OFF >/dev/null
pmc_phase fuzz build 600 cmake --build build/fuzz -j "$PMC_JOBS" --target fuzzers || exit 1
ART=build/fuzz/artifacts
rm -rf "$ART" && mkdir -p "$ART"
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:abort_on_error=0"

targets=()
for exe in build/fuzz/fuzz/fuzz_*; do
  name="$(basename "$exe")"
  [[ -x "$exe" && "$name" != fuzz_make_* ]] && targets+=("$name")
done
((${#targets[@]})) || { echo "fuzz: no fuzz targets built"; exit 1; }
SECS=$((TOTAL / ${#targets[@]}))
((SECS >= 1)) || SECS=1
echo "fuzz: ${#targets[@]} targets share $TOTAL s: $SECS s each"

# Runs the target in a subshell with its options file (fuzz/options/<target>.env).
run_target() {
  local name="$1"
  shift
  (
    PMC_FUZZ_ARGS=""
    [[ -f "fuzz/options/$name.env" ]] && set -a && source "fuzz/options/$name.env" && set +a
    # shellcheck disable=SC2086
    "build/fuzz/fuzz/$name" "${LIMITS[@]}" $PMC_FUZZ_ARGS "$@"
  )
}

failed=()
total=0
for name in "${targets[@]}"; do
  ok=1
  # Every input ever found to crash the target is replayed first: each must now pass.
  replayed=0
  if [[ -d "fuzz/known-crashes/$name" ]]; then
    for input in "fuzz/known-crashes/$name"/*; do
      [[ -f "$input" ]] || continue
      replayed=$((replayed + 1))
      if ! run_target "$name" "$input" >"$ART/$name-replay.log" 2>&1; then
        echo "fuzz: $name: the kept crash input $input fails again:"
        grep -E 'ERROR|SUMMARY|runtime error|fuzz:' "$ART/$name-replay.log" | head -8
        ok=0
      fi
    done
  fi
  work="build/fuzz/corpus-run/$name"
  rm -rf "$work" && mkdir -p "$work"
  if [[ -d "fuzz/corpus/$name" ]]; then cp -r "fuzz/corpus/$name/." "$work/"
  else echo "fuzz: $name has no seed corpus in fuzz/corpus/$name"; fi
  log="$ART/$name.log"
  run_target "$name" -max_total_time="$SECS" -print_final_stats=1 -artifact_prefix="$ART/$name-" \
    "$work" >"$log" 2>&1 || ok=0
  execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  execs="${execs:-0}"
  total=$((total + execs))
  saved=0
  for input in "$ART/$name"-{crash,leak,timeout,oom,slow-unit}-*; do
    [[ -f "$input" ]] || continue
    saved=$((saved + 1))
    echo "fuzz: $name: failing input $input (keep it in fuzz/known-crashes/$name/ once fixed):"
    run_target "$name" "$input" 2>&1 | grep -E 'ERROR|SUMMARY|runtime error|fuzz:|#[0-9]+ 0x.* in pmc::' | head -8 || true
  done
  ((saved == 0)) || ok=0
  msg="fuzz: $name: $execs executions in $SECS s, corpus $(ls "$work" | wc -l) files, $replayed kept crash input(s) replayed"
  if ((ok)); then
    echo "$msg: ok"
    pmc_record fuzz 1 0
  else
    echo "$msg: FAILED (see $log)"
    failed+=("$name")
    pmc_record fuzz 0 1
  fi
done
echo "fuzz: $total executions in total"
((${#failed[@]} == 0)) || { echo "fuzz: failed targets: ${failed[*]}"; exit 1; }
