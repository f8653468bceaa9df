pantilt_add_test_executable(control_tests
  SOURCES servo_law_test.cc command_limiter_test.cc latency_compensation_test.cc
          predicted_search_test.cc
  LIBS pantilt::control)
