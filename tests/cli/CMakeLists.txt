pmc_add_test_suite(test_cli SOURCES cli_test.cpp LIBS pmc::core)
