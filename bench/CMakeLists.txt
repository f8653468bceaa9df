# Each part adds its benchmark executables below. Run them by hand (not part of ctest):
#   build/bin/sim_bench
add_executable(sim_bench sim_bench.cc)
target_link_libraries(sim_bench PRIVATE pantilt::sim benchmark::benchmark pantilt_warnings)

add_executable(mpc_bench mpc_bench.cc)
# Shares the deterministic closed-loop harness of the MPC tests.
target_include_directories(mpc_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/mpc)
target_link_libraries(mpc_bench PRIVATE pantilt::control benchmark::benchmark pantilt_warnings)

add_executable(perception_bench perception_bench.cc)
target_link_libraries(perception_bench PRIVATE pantilt::renderer benchmark::benchmark
                      pantilt_warnings)
add_executable(drivers_bench drivers_bench.cc)
target_link_libraries(drivers_bench PRIVATE pantilt::drivers_emulator benchmark::benchmark pantilt_warnings)

# LD_PRELOAD shim timing every MUMPS call by phase (see its header); built where MUMPS's C
# header is (it comes with Ipopt's development package).
find_path(DMUMPS_C_INCLUDE_DIR dmumps_c.h PATH_SUFFIXES MUMPS)
if(DMUMPS_C_INCLUDE_DIR)
  add_library(mumps_call_timer MODULE mumps_call_timer.cc)
  target_include_directories(mumps_call_timer PRIVATE ${DMUMPS_C_INCLUDE_DIR})
  target_link_libraries(mumps_call_timer PRIVATE ${CMAKE_DL_LIBS} pantilt_warnings)
  set_target_properties(mumps_call_timer PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
endif()
