# Reconstruction benchmarks: fig9-size recon (in memory and file to file) and `bart fft -i 7`
# on the same k-space, side by side. Run: build/release/bench/bench_recon (never in CI).
pmc_add_bench(bench_recon SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_recon.cpp LIBS pmc::recon)
target_include_directories(bench_recon PRIVATE ${PROJECT_SOURCE_DIR}/tests/recon)
