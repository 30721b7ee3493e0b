# Reliability: the tracker's resident memory and log size under a long query soak.
# Run: build/release/bench/bench_reliability   (about a minute; needs build/release/pmcsim)
pmc_add_bench(bench_reliability SOURCES bench_reliability.cpp LIBS pmc::tracker pmc::firmware)
