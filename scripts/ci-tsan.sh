#!/usr/bin/env bash
# Stage "tsan": the suites with threads and sockets under ThreadSanitizer: the tracker
# (test_tracker), the real-time loop (test_realtime, tests/realtime/), reproduce's idle worker
# (test_experiments, tests/experiments/) and FFTW planning from recon and seqsim on concurrent
# threads (test_core, tests/core/). Only those targets and
# pmcsim are built; the rest of the project is single-threaded per call or covered by asan
# (tests/loop is the virtual-clock loop: one thread per scan, Fig 9-sized, too slow under TSan).
# PMC_TSAN_SUITES overrides the list; a suite whose folder is not in the tree yet is skipped
# with a note, but at least one must run.
set -euo pipefail
source "$(dirname "$0")/ci-env.sh"
cd "$PMC_ROOT"
cmake --preset tsan >/dev/null
targets="$(cmake --build build/tsan --target help | sed -n 's/^\([A-Za-z0-9_]*\): .*/\1/p')"
suites=()
for s in ${PMC_TSAN_SUITES:-test_tracker test_realtime test_experiments test_core}; do
  if grep -qx "$s" <<<"$targets"; then suites+=("$s"); else echo "tsan: no target $s yet, skipped"; fi
done
((${#suites[@]})) || { echo "tsan: no suites to run"; exit 1; }
pmc_phase tsan build 900 cmake --build build/tsan -j "$PMC_JOBS" --target pmcsim "${suites[@]}" || exit 1
label="^($(IFS='|'; echo "${suites[*]}"))\$"
# Whole real-time scans followed by the engine (test_realtime_e2e, label e2e) run in the ci stage
# only: the engine under TSan took over the 300 s test timeout on the loaded 2 cores. The real-time
# loop's threads (TR loop, tracker client, SIGINT flag) run here in RealtimeInterrupt.*.
junit="$PMC_ROOT/build/tsan/ctest.xml"
rm -f "$junit"
rc=0
pmc_phase tsan test 400 --log build/tsan/ctest.log ctest --test-dir build/tsan -L "$label" -LE '^e2e$' \
  -j "$PMC_JOBS" --output-on-failure --timeout 300 --output-junit "$junit" || rc=$?
pmc_record_ctest tsan "$junit"
exit "$rc"
