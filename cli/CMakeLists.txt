# One binary, one short file per subcommand (cmd_*.cpp registers itself).
file(GLOB PMC_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(pmcsim ${PMC_CLI_SOURCES})
target_link_libraries(pmcsim PRIVATE pmc::recon pmc::seqsim pmc::tracker pmc::board pmc::phantoms
  pmc::firmware nlohmann_json::nlohmann_json)
pmc_set_warnings(pmcsim)
set_target_properties(pmcsim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
