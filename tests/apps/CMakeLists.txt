# Unit tests of the shared app support (shards, spec hash); not a program test.
pantilt_add_test_executable(app_support_tests SOURCES app_support_test.cc LIBS pantilt_app_support)

add_test(NAME follow_sim.end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/follow_sim_test.sh $<TARGET_FILE:follow_sim>)
add_test(NAME follow_compare.end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/follow_compare_test.sh
                 $<TARGET_FILE:follow_compare> ${CMAKE_CURRENT_SOURCE_DIR}/data/servo-fast.yaml)
# The README's rendered-camera line example (20 s of rendered frames, about a minute of CPU).
add_test(NAME follow_sim.readme_line_vision
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/readme_line_vision_test.sh $<TARGET_FILE:follow_sim>)
# The plot scripts (Debian's python3-matplotlib) on a short run, a compare folder and a sweep.
add_test(NAME plot_scripts.tiny_inputs
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/plot_scripts_test.py
                 $<TARGET_FILE_DIR:follow_sim>)
add_test(NAME follow_tune.end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/follow_tune_test.sh
                 $<TARGET_FILE:follow_tune> ${CMAKE_CURRENT_SOURCE_DIR}/data/sweep-gains.yaml)
add_test(NAME follow_soak.short
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/follow_soak_test.sh $<TARGET_FILE:follow_soak>)
add_test(NAME dxl_tools.end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/dxl_tools_test.sh $<TARGET_FILE_DIR:follow_sim>)
add_test(NAME follow_sim.external_bus
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/follow_sim_external_bus_test.sh $<TARGET_FILE_DIR:follow_sim>)
add_test(NAME follow_robot.dry_run
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/follow_robot_test.sh $<TARGET_FILE_DIR:follow_sim>)
add_test(NAME follow_robot.links_no_simulator
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/follow_robot_links_test.sh $<TARGET_FILE:follow_robot>)
add_test(NAME follow_track_eval.end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/follow_track_eval_test.sh
                 $<TARGET_FILE_DIR:follow_track>)
add_test(NAME calibrate_tilt.end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/calibrate_tilt_test.sh $<TARGET_FILE_DIR:follow_sim>)
# Every program's bad invocations (exit code, first stderr line, nothing left behind): seconds.
add_test(NAME programs.bad_invocations
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bad_invocations_test.sh $<TARGET_FILE_DIR:follow_sim>)
# --help of every program apps/ builds: required flags named, every default shown (a second).
add_test(NAME programs.help
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/help_test.sh $<TARGET_FILE_DIR:follow_sim>
                 ${PROJECT_SOURCE_DIR}/apps)
# The Slurm job-array templates on a one-node cluster the test starts itself (skipped, exit 77,
# only where the daemons cannot run).
add_test(NAME slurm.campaign
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_campaign_test.sh $<TARGET_FILE_DIR:follow_tune>
                 ${PROJECT_SOURCE_DIR}/scripts ${CMAKE_CURRENT_SOURCE_DIR}/data/sweep-gains.yaml)
set_tests_properties(slurm.campaign PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)

# The programs' end-to-end tests carry the label `program`: scripts/test.sh runs them on the
# Release build (ctest -L program) and scripts/sanitize.sh everything else (-LE program).
get_property(program_tests DIRECTORY PROPERTY TESTS)
set_tests_properties(${program_tests} PROPERTIES LABELS program)
