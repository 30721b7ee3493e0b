# Fuzz targets owned by the reliability work (docs/RELIABILITY.md): file readers.
pmc_add_fuzzer(fuzz_motion_csv SOURCES fuzz_motion_csv.cpp LIBS pmc::phantoms)
pmc_add_fuzzer(fuzz_nifti SOURCES fuzz_nifti.cpp LIBS pmc::recon)
pmc_add_fuzzer(fuzz_ismrmrd SOURCES fuzz_ismrmrd.cpp LIBS pmc::recon)
# Seed writer for the binary corpora (not a fuzzer; run by hand, its output is committed).
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE pmc::recon ISMRMRD::ISMRMRD)
target_include_directories(fuzz_make_seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests/recon)
set_target_properties(fuzz_make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
pmc_set_warnings(fuzz_make_seeds)
target_link_options(fuzz_make_seeds PRIVATE -fsanitize=fuzzer-no-link,${PMC_FUZZ_SANITIZE})
# The protocol loader arrives with seqsim; the target exists once its header does.
if(EXISTS ${PROJECT_SOURCE_DIR}/seqsim/include/pmc/seqsim/protocol.hpp)
  pmc_add_fuzzer(fuzz_protocol_toml SOURCES fuzz_protocol_toml.cpp LIBS pmc::seqsim)
endif()
