# One fig9-size rigid registration (256x228x32 at 0.7x0.7x4 mm): pmc ITK v4 against Debian elastix
# on the same pair in the same run. Run: build/release/bench/bench_register (elastix on PATH).
pmc_add_bench(bench_register SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_register.cpp
  LIBS pmc::recon pmc::phantoms)
