file(GLOB PMC_TEST_TRACKER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pmc_add_test_suite(test_tracker SOURCES ${PMC_TEST_TRACKER_SOURCES} LIBS pmc::tracker pmc::firmware)
