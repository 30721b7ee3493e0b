file(GLOB PMC_PHANTOMS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
pmc_add_test_suite(test_phantoms SOURCES ${PMC_PHANTOMS_TEST_SOURCES} LIBS pmc::phantoms pmc::recon)
