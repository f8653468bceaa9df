pantilt_add_test_executable(mpc_tests
  SOURCES agreement_test.cc multiple_shooting_test.cc ceres_sensitivity_test.cc controller_test.cc
          ipopt_status_test.cc
  LIBS pantilt::control)
