#!/usr/bin/env bash
# Fresh Debian 12 machine -> installed packages, release build, the main job on embedded defaults.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset release
# Only the binary: `pmcsim reproduce all` runs it and, from the checkout, scripts/make_report.py,
# scripts/plots.py and docs/paper/ (with /usr/bin/python3); the tests and benchmarks are built by
# scripts/run-tests.sh or `cmake --build --preset release`.
cmake --build --preset release -j "$(nproc)" --target pmcsim
OUT="${1:-results}"
mkdir -p "$OUT"
./build/release/pmcsim reproduce all --out "$OUT"
echo "open $OUT/report.html (figures in $OUT/figures, tables in $OUT/table1.md and $OUT/fig9_metrics.csv)"
