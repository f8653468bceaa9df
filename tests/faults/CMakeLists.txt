pantilt_add_test_executable(faults_tests
  SOURCES faults_test.cc
  LIBS pantilt_fault_runs)
