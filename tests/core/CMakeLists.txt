# core/: FFTW planning from recon and seqsim on concurrent threads (run under TSan in the tsan
# stage), the error kinds, the huge-page allocator, the shared limits.
pmc_add_test_suite(test_core
  SOURCES fftw_concurrency_test.cpp error_test.cpp huge_pages_test.cpp limits_test.cpp
  LIBS pmc::core pmc::seqsim pmc::recon pmc::phantoms pmc::experiments)
# recon's plan cache (recon/src/fft_plan.hpp): the plans its reconstruction runs.
target_include_directories(test_core PRIVATE ${PROJECT_SOURCE_DIR}/recon/src)
