include(GoogleTest)
# pmc_add_test_suite(NAME SOURCES ... LIBS ...): one googletest binary per area.
function(pmc_add_test_suite name)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE PMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PMC_BINARY_DIR="${PROJECT_BINARY_DIR}" PMCSIM_EXE="$<TARGET_FILE:pmcsim>")
  pmc_set_warnings(${name})
  add_dependencies(${name} pmcsim)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS ${name})
endfunction()

foreach(area firmware board phantoms tracker seqsim recon loop cli reproduce e2e realtime)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
