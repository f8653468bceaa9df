pantilt_add_test_executable(sim_tests
  SOURCES simulator_test.cc scenario_loader_test.cc person_sensor_test.cc
          scenario_generator_test.cc mpc_closed_loop_test.cc hardware_in_loop_test.cc
          estimation_wiring_test.cc vision_loop_test.cc world_occluder_test.cc
          world_room_test.cc
          lost_accounting_test.cc lost_scenarios_test.cc
          latency_loop_test.cc mount_offsets_test.cc
          limit_check_test.cc sub_quantum_rate_test.cc solver_metrics_test.cc
  LIBS pantilt::sim)
