pmc_add_test_suite(test_firmware
  SOURCES vector_math_test.cpp triad_test.cpp filter_test.cpp no_heap_test.cpp
  LIBS pmc::firmware Eigen3::Eigen)
