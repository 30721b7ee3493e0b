pmc_add_test_suite(test_board
  SOURCES test_ellipsoid_fit.cpp test_calibration.cpp test_accuracy.cpp test_emulator.cpp test_device_cli.cpp test_table1.cpp
  LIBS pmc::board pmc::firmware pmc::phantoms Eigen3::Eigen)
