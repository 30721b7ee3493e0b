# Scan protocols, TR loop, orientation sources, Bloch-lite k-space engine, ISMRMRD writer.
file(GLOB PMC_SEQSIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pmc_add_library(seqsim SOURCES ${PMC_SEQSIM_SOURCES})
target_link_libraries(pmc_seqsim PUBLIC pmc::phantoms pmc::core Eigen3::Eigen
  ISMRMRD::ISMRMRD PkgConfig::FFTW3F ${FFTW3F_THREADS_LIB} tomlplusplus::tomlplusplus Threads::Threads)
# The raw writer silences HDF5's own error printing and keeps HDF5's exit-time cleanup from
# touching a file whose close failed (docs/RELIABILITY.md, full disk).
find_package(HDF5 REQUIRED COMPONENTS C)
target_link_libraries(pmc_seqsim PRIVATE HDF5::HDF5)
