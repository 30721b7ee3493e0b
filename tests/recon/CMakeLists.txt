# One suite for recon/: every tests/recon/*_test.cpp is part of it (other recon helpers add files here).
file(GLOB PMC_RECON_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
pmc_add_test_suite(test_recon SOURCES ${PMC_RECON_TESTS} LIBS pmc::recon)
