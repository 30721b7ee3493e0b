pmc_add_test_suite(test_board
  SOURCES ellipsoid_fit_test.cpp calibration_test.cpp accuracy_test.cpp emulator_test.cpp device_cli_test.cpp table1_test.cpp
          pose_tracker_test.cpp
  LIBS pmc::board pmc::firmware pmc::phantoms Eigen3::Eigen)
