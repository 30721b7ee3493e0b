# The simulated world: phantoms, motion, scanner geometry.
file(GLOB PMC_PHANTOMS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pmc_add_library(phantoms SOURCES ${PMC_PHANTOMS_SOURCES})
target_link_libraries(pmc_phantoms PUBLIC pmc::core Eigen3::Eigen)
