pmc_add_bench(bench_phantoms SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_phantoms.cpp LIBS pmc::phantoms)
