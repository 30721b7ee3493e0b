# Reconstruction, NIfTI I/O, registration, comparison, image panels. Only recon/ sees ITK.
file(GLOB PMC_RECON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pmc_add_library(recon SOURCES ${PMC_RECON_SOURCES})
target_link_libraries(pmc_recon PUBLIC pmc::core Eigen3::Eigen ISMRMRD::ISMRMRD
  PkgConfig::FFTW3F ${FFTW3F_THREADS_LIB} PNG::PNG ZLIB::ZLIB nlohmann_json::nlohmann_json
  Threads::Threads PRIVATE ${ITK_LIBRARIES})
target_include_directories(pmc_recon SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
# The ISMRMRD reader reads acquisitions in bulk through HDF5's C API (ISMRMRD itself uses HDF5).
find_package(HDF5 REQUIRED COMPONENTS C)
target_link_libraries(pmc_recon PRIVATE HDF5::HDF5)
# ITK 5.2's headers bring its internal Eigen 3.3.9 (itk_eigen.h) under the same namespace and
# include guards as the system Eigen 3.4 that every other TU uses: this TU then instantiated
# Eigen 3.3.9 templates (e.g. the Matrix3d product loop) with the same mangled names but another
# layout, and the linker could pick them for all of pmcsim (an ODR violation: SIGSEGV in
# `pmcsim device` under TSan, docs/RELIABILITY.md). Make ITK's headers use the system Eigen.
set_source_files_properties(src/register_itk.cpp PROPERTIES COMPILE_DEFINITIONS ITK_USE_SYSTEM_EIGEN)
# Under ASan, register_itk.cpp is compiled without ASan (UBSan stays): nearly all of its code is
# ITK's registration templates (third-party), and instrumenting them made every registration test
# 20-40x slower, too slow for CI (docs/RELIABILITY.md, "CI shape"); our code around it runs under ASan.
if(PMC_SANITIZE MATCHES "address")
  set_property(SOURCE src/register_itk.cpp APPEND PROPERTY COMPILE_OPTIONS -fno-sanitize=address)
endif()
