#!/usr/bin/env bash
# Stage "tsan": the suites with threads and sockets (the tracker, the real-time loop) under
# ThreadSanitizer. Only those targets are built (tests/loop is the virtual-clock loop: one thread
# per scan, Fig 9-sized, too slow under TSan; add a real-time loop suite here when it exists).
# The rest of the project is single-threaded
# per call or covered by asan. PMC_TSAN_SUITES overrides the list; suites not (yet) defined
# in the tree are skipped with a note.
set -euo pipefail
source "$(dirname "$0")/ci-env.sh"
cd "$PMC_ROOT"
cmake --preset tsan >/dev/null
targets="$(cmake --build build/tsan --target help | sed -n 's/^\([A-Za-z0-9_]*\): .*/\1/p')"
suites=()
for s in ${PMC_TSAN_SUITES:-test_tracker}; do
  if grep -qx "$s" <<<"$targets"; then suites+=("$s"); else echo "tsan: no target $s yet, skipped"; fi
done
((${#suites[@]})) || { echo "tsan: no suites to run"; exit 1; }
cmake --build build/tsan -j "$PMC_JOBS" --target pmcsim "${suites[@]}"
label="^($(IFS='|'; echo "${suites[*]}"))\$"
ctest --test-dir build/tsan -L "$label" -j "$PMC_JOBS" --output-on-failure --timeout 900
