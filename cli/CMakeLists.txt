# Experiment glue (sees every library; no physics): whole scans, the paper's experiments.
file(GLOB PMC_EXPERIMENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/experiments/*.cpp)
add_library(pmc_experiments STATIC ${PMC_EXPERIMENT_SOURCES})
add_library(pmc::experiments ALIAS pmc_experiments)
target_include_directories(pmc_experiments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pmc_experiments PUBLIC pmc::recon pmc::loop pmc::seqsim pmc::tracker pmc::board pmc::phantoms
  pmc::firmware Threads::Threads)
pmc_set_warnings(pmc_experiments)

# One binary, one short file per subcommand (cmd_*.cpp registers itself).
file(GLOB PMC_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(pmcsim ${PMC_CLI_SOURCES})
target_link_libraries(pmcsim PRIVATE pmc::experiments nlohmann_json::nlohmann_json)
# Only the file that needs the checkout's path gets it: an absolute path on every command line would
# make each clone miss the compiler cache for the whole binary.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cmd_reproduce.cpp PROPERTIES
  COMPILE_DEFINITIONS PMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
pmc_set_warnings(pmcsim)
set_target_properties(pmcsim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
