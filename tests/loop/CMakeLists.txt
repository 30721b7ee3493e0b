# The closed loop (loop/): virtual-clock tracker source, scan log, end-to-end loop tests.
file(GLOB PMC_LOOP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
pmc_add_test_suite(test_loop SOURCES ${PMC_LOOP_TESTS}
  LIBS pmc::experiments pmc::loop pmc::seqsim pmc::recon pmc::board pmc::tracker pmc::phantoms)
