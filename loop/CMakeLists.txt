# The closed loop: the device emulator feeding the real tracker parser and store on the scan's
# clock (virtual), or queries to a running `pmcsim tracker` over TCP (real time); the per-TR log.
file(GLOB PMC_LOOP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pmc_add_library(loop SOURCES ${PMC_LOOP_SOURCES})
target_link_libraries(pmc_loop PUBLIC pmc::seqsim pmc::board pmc::tracker pmc::phantoms pmc::core
  Eigen3::Eigen Threads::Threads)

# The virtual clock's recorded query delays (data/query_delay_us.csv, docs/realtime.md), compiled in
# so that a virtual run needs no file at run time; editing the file re-runs this.
set(PMC_QUERY_DELAYS ${PROJECT_SOURCE_DIR}/data/query_delay_us.csv)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PMC_QUERY_DELAYS})
file(STRINGS ${PMC_QUERY_DELAYS} pmc_delay_rows REGEX "^[0-9]")
list(LENGTH pmc_delay_rows pmc_delay_count)
if(pmc_delay_count EQUAL 0)
  message(FATAL_ERROR "${PMC_QUERY_DELAYS} holds no round trips")
endif()
list(JOIN pmc_delay_rows ",\n" pmc_delay_body)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/query_delays.cpp.in
  "// Generated from data/query_delay_us.csv by loop/CMakeLists.txt: do not edit.\n"
  "#include <cstddef>\nnamespace pmc::loop::detail {\n"
  "extern const double kRecordedQueryDelaysUs[];\nextern const std::size_t kRecordedQueryDelayCount;\n"
  "const double kRecordedQueryDelaysUs[] = {\n${pmc_delay_body}};\n"
  "const std::size_t kRecordedQueryDelayCount = ${pmc_delay_count};\n}  // namespace pmc::loop::detail\n")
configure_file(${CMAKE_CURRENT_BINARY_DIR}/query_delays.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/query_delays.cpp COPYONLY)
target_sources(pmc_loop PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/query_delays.cpp)
