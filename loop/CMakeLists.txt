# The closed loop: the device emulator feeding the real tracker parser and store on the scan's
# clock (virtual), or queries to a running `pmcsim tracker` over TCP (real time); the per-TR log.
file(GLOB PMC_LOOP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pmc_add_library(loop SOURCES ${PMC_LOOP_SOURCES})
target_link_libraries(pmc_loop PUBLIC pmc::seqsim pmc::board pmc::tracker pmc::phantoms pmc::core
  Eigen3::Eigen Threads::Threads)
