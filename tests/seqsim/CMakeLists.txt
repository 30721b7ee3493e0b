pmc_add_test_suite(test_seqsim
  SOURCES protocol_test.cpp nufft_test.cpp analytic_test.cpp conventions_test.cpp effects_test.cpp nodes_test.cpp
          nodes_pose_test.cpp shared_test.cpp chunks_test.cpp raw_test.cpp cli_scan_test.cpp gradnl_test.cpp gradnl_image_test.cpp
          bake_test.cpp object_cache_test.cpp separable_test.cpp fft_table_test.cpp cli_field_maps_test.cpp
          noise_stage_test.cpp spin_history_test.cpp engine_plan_test.cpp effect_units_test.cpp
          first_pose_frame_test.cpp fov_shift_test.cpp
  LIBS pmc::seqsim pmc::recon pmc::phantoms PkgConfig::FFTW3F ISMRMRD::ISMRMRD)
# The spin history's recursion (seqsim/src/spin_history.hpp) against the test's own; the effect
# units (seqsim/src/effect_units.hpp).
target_include_directories(test_seqsim PRIVATE ${PROJECT_SOURCE_DIR}/seqsim/src)
