# The project's exception type, header-only, usable by every host library.
add_library(pmc_error INTERFACE)
add_library(pmc::error ALIAS pmc_error)
target_include_directories(pmc_error INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# The simulated world: phantoms, motion, scanner geometry.
file(GLOB PMC_PHANTOMS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pmc_add_library(phantoms SOURCES ${PMC_PHANTOMS_SOURCES})
target_link_libraries(pmc_phantoms PUBLIC pmc::error Eigen3::Eigen)
