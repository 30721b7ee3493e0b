# The real-time closed loop and its faults (docs/realtime.md, docs/RELIABILITY.md): device, tracker and scan as three
# processes. Labelled test_realtime; the TSan stage runs it (scripts/ci-tsan.sh).
file(GLOB PMC_REALTIME_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
pmc_add_test_suite(test_realtime SOURCES ${PMC_REALTIME_TESTS} LIBS pmc::loop pmc::seqsim pmc::tracker pmc::firmware ISMRMRD::ISMRMRD)
target_include_directories(test_realtime PRIVATE ${PROJECT_SOURCE_DIR}/tests/e2e ${PROJECT_SOURCE_DIR}/tests/tracker)
