# Reconstruction, NIfTI I/O, registration, comparison, image panels. Only recon/ sees ITK.
file(GLOB PMC_RECON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pmc_add_library(recon SOURCES ${PMC_RECON_SOURCES})
target_link_libraries(pmc_recon PUBLIC pmc::error Eigen3::Eigen ISMRMRD::ISMRMRD
  PkgConfig::FFTW3F ${FFTW3F_THREADS_LIB} PNG::PNG ZLIB::ZLIB nlohmann_json::nlohmann_json
  Threads::Threads PRIVATE ${ITK_LIBRARIES})
target_include_directories(pmc_recon SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
# The ISMRMRD reader reads acquisitions in bulk through HDF5's C API (ISMRMRD itself uses HDF5).
find_package(HDF5 REQUIRED COMPONENTS C)
target_link_libraries(pmc_recon PRIVATE HDF5::HDF5)
