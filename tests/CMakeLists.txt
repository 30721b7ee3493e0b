include(GoogleTest)
set(PMC_TEST_PATHS_HEADER ${CMAKE_CURRENT_SOURCE_DIR}/pmc_test_paths.hpp)
set(PMC_TEST_ENV_FILE ${CMAKE_CURRENT_BINARY_DIR}/pmc_test_env.cmake)
# Included by every test directory's CTestTestfile ahead of gtest discovery: ctest's own
# environment, inherited by the discovery run and by every test.
file(GENERATE OUTPUT ${PMC_TEST_ENV_FILE} CONTENT
"set(ENV{PMCSIM_EXE} [==[$<TARGET_FILE:pmcsim>]==])
set(ENV{PMC_SOURCE_DIR} [==[${PROJECT_SOURCE_DIR}]==])
set(ENV{PMC_BINARY_DIR} [==[${PROJECT_BINARY_DIR}]==])
")
# pmc_add_test_suite(NAME [E2E] SOURCES ... LIBS ...): one googletest binary per area. Its tests
# carry the label NAME; with E2E instead the label `e2e`: heavy end-to-end tests (whole reproduce
# runs, full-size scans, several real processes), run by the ci stage and left out of the sanitizer
# stages (docs/RELIABILITY.md, "CI shape"). One label each: gtest_discover_tests flattens a
# list-valued property into set_tests_properties' arguments. The E2E suites are listed in the build
# folder's e2e-suites.txt. Their tests run alone (RUN_SERIAL): they time real processes against the
# wall clock (the real-time loop's misses and ages), which a concurrent test on the same 2 cores
# would skew.
set_property(GLOBAL PROPERTY PMC_E2E_SUITES "")
function(pmc_add_test_suite name)
  cmake_parse_arguments(A "E2E" "" "SOURCES;LIBS" ${ARGN})
  set(label ${name})
  set(serial FALSE)
  if(A_E2E)
    set(label e2e)
    set(serial TRUE)
    set_property(GLOBAL APPEND PROPERTY PMC_E2E_SUITES ${name})
  endif()
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  # PMCSIM_EXE, PMC_SOURCE_DIR, PMC_BINARY_DIR: read from the environment (pmc_test_paths.hpp),
  # which ctest sets from pmc_test_env.cmake before discovery and before every test. No absolute
  # path on the compile line, so a clone at another path hits ccache for every test TU.
  target_compile_options(${name} PRIVATE -include ${PMC_TEST_PATHS_HEADER})
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${PMC_TEST_ENV_FILE})
  pmc_set_warnings(${name})
  add_dependencies(${name} pmcsim)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS ${label} RUN_SERIAL ${serial})
endfunction()

foreach(area core firmware board phantoms tracker seqsim recon loop cli experiments reproduce e2e realtime reference)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
get_property(PMC_E2E_SUITES GLOBAL PROPERTY PMC_E2E_SUITES)
list(JOIN PMC_E2E_SUITES "\n" PMC_E2E_SUITES_TEXT)
file(WRITE ${PROJECT_BINARY_DIR}/e2e-suites.txt "${PMC_E2E_SUITES_TEXT}\n")
