# End-to-end fault injection through the real pmcsim binary (docs/RELIABILITY.md).
# Reuses the recon suite's synthetic ISMRMRD writer and the tracker suite's packet maker.
file(GLOB PMC_E2E_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
pmc_add_test_suite(test_e2e SOURCES ${PMC_E2E_TESTS} LIBS pmc::recon pmc::tracker pmc::firmware
  ISMRMRD::ISMRMRD)
target_include_directories(test_e2e PRIVATE ${PROJECT_SOURCE_DIR}/tests/recon
  ${PROJECT_SOURCE_DIR}/tests/tracker)
