# One suite for recon/: every tests/recon/*_test.cpp is part of it (a new test file joins by its name).
file(GLOB PMC_RECON_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
pmc_add_test_suite(test_recon SOURCES ${PMC_RECON_TESTS} LIBS pmc::recon)
