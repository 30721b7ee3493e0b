# Engine throughput (Google Benchmark) and the side-by-side with `bart nufft` (a plain program:
# bench_seqsim_bart, run by hand; see docs/engine.md).
pmc_add_bench(bench_seqsim SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_seqsim.cpp
  LIBS pmc::seqsim pmc::phantoms)
add_executable(bench_seqsim_bart ${CMAKE_CURRENT_LIST_DIR}/bench_seqsim_bart.cpp)
target_link_libraries(bench_seqsim_bart PRIVATE pmc::seqsim)
pmc_set_warnings(bench_seqsim_bart)
add_executable(bench_seqsim_nodes ${CMAKE_CURRENT_LIST_DIR}/bench_seqsim_nodes.cpp)
target_link_libraries(bench_seqsim_nodes PRIVATE pmc::seqsim pmc::phantoms)
pmc_set_warnings(bench_seqsim_nodes)
add_executable(bench_seqsim_object_cache ${CMAKE_CURRENT_LIST_DIR}/bench_seqsim_object_cache.cpp)
target_link_libraries(bench_seqsim_object_cache PRIVATE pmc::seqsim pmc::phantoms)
pmc_set_warnings(bench_seqsim_object_cache)
add_executable(bench_fft_sizes ${CMAKE_CURRENT_LIST_DIR}/bench_fft_sizes.cpp)
target_link_libraries(bench_fft_sizes PRIVATE pmc::seqsim pmc::core)
pmc_set_warnings(bench_fft_sizes)
