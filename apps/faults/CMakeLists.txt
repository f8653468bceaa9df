# Fault injection in the hardware-in-the-loop closed loop. The runs live in a library so that
# tests/faults checks the same code the program runs.
add_library(pantilt_fault_runs STATIC fault_runs.cc)
target_include_directories(pantilt_fault_runs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pantilt_fault_runs PUBLIC pantilt::sim PRIVATE pantilt_warnings)

add_executable(follow_faults follow_faults.cc)
target_link_libraries(follow_faults PRIVATE pantilt_fault_runs pantilt_app_support CLI11::CLI11
                      spdlog::spdlog pantilt_warnings)
