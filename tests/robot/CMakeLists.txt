pantilt_add_test_executable(robot_tests
  SOURCES robot_config_test.cc pipeline_test.cc actuation_failures_test.cc trace_test.cc
  LIBS pantilt::robot)
