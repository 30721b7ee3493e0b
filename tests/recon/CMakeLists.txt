file(GLOB PMC_RECON_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
pmc_add_test_suite(test_recon SOURCES ${PMC_RECON_TESTS} LIBS pmc::recon pmc::phantoms)
