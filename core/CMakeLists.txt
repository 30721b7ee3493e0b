# The layer every host library stands on: the error type, FFTW planning, huge-page allocation.
file(GLOB PMC_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pmc_add_library(core SOURCES ${PMC_CORE_SOURCES})
target_link_libraries(pmc_core PUBLIC PkgConfig::FFTW3F ${FFTW3F_THREADS_LIB} Threads::Threads)
