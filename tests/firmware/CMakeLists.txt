pmc_add_test_suite(test_firmware
  SOURCES test_vector_math.cpp test_triad.cpp test_filter.cpp test_no_heap.cpp
  LIBS pmc::firmware Eigen3::Eigen)
