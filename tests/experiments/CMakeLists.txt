# Experiment glue that can be tested without whole scans: the idle worker that overlaps reproduce's
# post-processing with its scans (fast: run under ASan and TSan too).
pmc_add_test_suite(test_experiments SOURCES idle_worker_test.cpp LIBS pmc::experiments)
