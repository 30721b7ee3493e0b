# Host-only device tools: virtual board, device emulator, calibration fit.
file(GLOB PMC_BOARD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pmc_add_library(board SOURCES ${PMC_BOARD_SOURCES})
target_link_libraries(pmc_board PUBLIC pmc::firmware pmc::phantoms Eigen3::Eigen Threads::Threads)
