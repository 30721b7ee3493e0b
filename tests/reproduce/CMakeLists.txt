# `pmcsim reproduce --quick` end to end and the full-size acceptance (label e2e: ci stage only).
pmc_add_test_suite(test_reproduce E2E SOURCES reproduce_test.cpp acceptance_test.cpp LIBS pmc::recon)
