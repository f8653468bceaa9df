pantilt_add_test_executable(estimation_tests
  SOURCES image_drift_estimator_test.cc person_height_estimator_test.cc tilt_calibration_test.cc
  LIBS pantilt::control pantilt::sim)
