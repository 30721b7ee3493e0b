# Tracker: query round trip vs a blocking TCP echo floor, 8-client throughput, p99 under abuse,
# ingest CPU cost. Run: build/release/bench/bench_tracker [--quick]
pmc_add_bench(bench_tracker SOURCES bench_tracker.cpp bench_tracker_net.cpp LIBS pmc::tracker Threads::Threads)
