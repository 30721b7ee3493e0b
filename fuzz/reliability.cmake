# Fuzz targets owned by the reliability work (docs/RELIABILITY.md): file readers.
pmc_add_fuzzer(fuzz_motion_csv SOURCES fuzz_motion_csv.cpp LIBS pmc::phantoms)
# The readers' sources are compiled into the targets (so they carry coverage) instead of linking
# pmc_recon: its registration code includes ITK 5.2, whose headers reject clang 14.
set(PMC_RECON_SRC ${PROJECT_SOURCE_DIR}/recon/src)
find_package(HDF5 REQUIRED COMPONENTS C)
pmc_add_fuzzer(fuzz_nifti SOURCES fuzz_nifti.cpp ${PMC_RECON_SRC}/nifti_read.cpp ${PMC_RECON_SRC}/nifti_header.cpp
  LIBS pmc::core Eigen3::Eigen ZLIB::ZLIB)
pmc_add_fuzzer(fuzz_ismrmrd SOURCES fuzz_ismrmrd.cpp ${PMC_RECON_SRC}/ismrmrd_read.cpp ${PMC_RECON_SRC}/ismrmrd_bulk.cpp
  LIBS pmc::core Eigen3::Eigen ISMRMRD::ISMRMRD HDF5::HDF5 Threads::Threads)
# fuzz_ismrmrd's seed writer (not a fuzzer; run by hand, its output is committed).
add_executable(fuzz_make_ismrmrd_seeds EXCLUDE_FROM_ALL make_ismrmrd_seeds.cpp
  ${PMC_RECON_SRC}/ismrmrd_bulk.cpp)
target_link_libraries(fuzz_make_ismrmrd_seeds PRIVATE HDF5::HDF5)
set_target_properties(fuzz_make_ismrmrd_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
foreach(t fuzz_nifti fuzz_ismrmrd fuzz_make_ismrmrd_seeds)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/recon/include ${PMC_RECON_SRC})
endforeach()
# Seed writer for the binary corpora (not a fuzzer; run by hand, its output is committed).
add_executable(fuzz_make_seeds EXCLUDE_FROM_ALL make_seeds.cpp)
# (needs pmc_recon's NIfTI writer: built only where ITK accepts the compiler)
target_link_libraries(fuzz_make_seeds PRIVATE pmc::recon ISMRMRD::ISMRMRD)
target_include_directories(fuzz_make_seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests/recon)
set_target_properties(fuzz_make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
pmc_set_warnings(fuzz_make_seeds)
target_link_options(fuzz_make_seeds PRIVATE -fsanitize=fuzzer-no-link,${PMC_FUZZ_SANITIZE})
# The protocol loader arrives with seqsim; the target exists once its header does.
if(EXISTS ${PROJECT_SOURCE_DIR}/seqsim/include/pmc/seqsim/protocol.hpp)
  pmc_add_fuzzer(fuzz_protocol_toml SOURCES fuzz_protocol_toml.cpp LIBS pmc::seqsim)
endif()
