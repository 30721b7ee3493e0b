# Experiment glue that can be tested without whole scans: the idle worker that overlaps reproduce's
# post-processing with its scans (fast: run under ASan and TSan too).
# The noise stage per scan: independent draws, the reuse of noiseless k-space, the background SD.
# The reuse fingerprint's coverage of the engine's options. The cost model's spin-history term.
pmc_add_test_suite(test_experiments SOURCES idle_worker_test.cpp noise_test.cpp fingerprint_test.cpp
  engine_cost_test.cpp
  LIBS pmc::experiments)
