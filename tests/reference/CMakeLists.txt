# Physics against independent references (docs/references.md): each test derives its expectation
# from first principles (analytic fields, Biot–Savart along the wire, a TR-by-TR recursion, a
# brute-force signal sum, a third-party SSIM) and shares no product code with it beyond file I/O
# and the call under test.
file(GLOB PMC_REFERENCE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
pmc_add_test_suite(test_reference SOURCES ${PMC_REFERENCE_TESTS}
  LIBS pmc::seqsim pmc::recon pmc::phantoms PkgConfig::FFTW3F ISMRMRD::ISMRMRD)
target_include_directories(test_reference PRIVATE ${PROJECT_SOURCE_DIR}/tests/seqsim)
