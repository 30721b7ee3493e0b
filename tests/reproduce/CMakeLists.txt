# `pmcsim reproduce --quick` end to end (minutes: run by the ci stage, not under sanitizers).
pmc_add_test_suite(test_reproduce SOURCES reproduce_test.cpp acceptance_test.cpp LIBS pmc::recon)
