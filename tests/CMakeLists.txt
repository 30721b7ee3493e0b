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
# pmc_add_test_suite(NAME SOURCES ... LIBS ...): one googletest binary per area.
function(pmc_add_test_suite name)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS" ${ARGN})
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
    PROPERTIES LABELS ${name})
endfunction()

foreach(area core firmware board phantoms tracker seqsim recon loop cli experiments reproduce e2e realtime)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
