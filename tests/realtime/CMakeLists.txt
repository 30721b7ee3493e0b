# The real-time closed loop and its faults (docs/realtime.md, docs/RELIABILITY.md): device, tracker
# and scan as three processes. test_realtime (the in-process source and the SIGINT tests) runs under
# TSan (scripts/ci-tsan.sh); test_realtime_e2e (whole real-time scans, then the engine) is e2e.
set(PMC_REALTIME_E2E_TESTS ${CMAKE_CURRENT_SOURCE_DIR}/realtime_loop_test.cpp)
file(GLOB PMC_REALTIME_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(REMOVE_ITEM PMC_REALTIME_TESTS ${PMC_REALTIME_E2E_TESTS})
set(PMC_REALTIME_LIBS pmc::loop pmc::seqsim pmc::tracker pmc::firmware ISMRMRD::ISMRMRD)
pmc_add_test_suite(test_realtime SOURCES ${PMC_REALTIME_TESTS} LIBS ${PMC_REALTIME_LIBS})
pmc_add_test_suite(test_realtime_e2e E2E SOURCES ${PMC_REALTIME_E2E_TESTS} LIBS ${PMC_REALTIME_LIBS})
foreach(t test_realtime test_realtime_e2e)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/tests/e2e ${PROJECT_SOURCE_DIR}/tests/tracker)
endforeach()
