# What every program shares (logging, error exit); no library of the project behind it, so that
# follow_robot can use it without linking the simulator.
# --version names the git revision of the build: git_revision.h is rewritten at build time, only
# when the revision changed.
set(PANTILT_REVISION_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/git_revision.h)
add_custom_target(pantilt_git_revision
                  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                          -DOUT=${PANTILT_REVISION_HEADER} -P ${PROJECT_SOURCE_DIR}/cmake/write_version.cmake
                  BYPRODUCTS ${PANTILT_REVISION_HEADER}
                  COMMENT "git revision for --version")
add_library(pantilt_cli STATIC cli_common.cc)
add_dependencies(pantilt_cli pantilt_git_revision)
target_include_directories(pantilt_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(pantilt_cli PRIVATE PANTILT_VERSION="${PROJECT_VERSION}")
target_link_libraries(pantilt_cli PUBLIC spdlog::spdlog CLI11::CLI11 PRIVATE pantilt_warnings)

# Variant files belong to the robot layer's keys only, so follow_robot reads them too.
add_library(pantilt_variant STATIC variant.cc)
target_include_directories(pantilt_variant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pantilt_variant PUBLIC pantilt::robot PRIVATE yaml-cpp pantilt_warnings)

add_library(pantilt_app_support STATIC plot_runner.cc run_matrix.cc sweep_spec.cc shard.cc
            versions.cc)
target_include_directories(pantilt_app_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pantilt_app_support PUBLIC pantilt::sim pantilt_cli pantilt_variant PRIVATE yaml-cpp
                      spdlog::spdlog PkgConfig::IPOPT Ceres::ceres pantilt_warnings)

add_executable(follow_sim follow_sim.cc)
target_link_libraries(follow_sim PRIVATE pantilt::sim pantilt_app_support CLI11::CLI11
                      spdlog::spdlog nlohmann_json::nlohmann_json pantilt_warnings)

add_executable(follow_compare follow_compare.cc)
target_link_libraries(follow_compare PRIVATE pantilt::sim pantilt_app_support CLI11::CLI11
                      spdlog::spdlog nlohmann_json::nlohmann_json yaml-cpp pantilt_warnings)
add_dependencies(follow_compare follow_sim)

add_executable(follow_tune follow_tune.cc)
target_link_libraries(follow_tune PRIVATE pantilt_app_support CLI11::CLI11 spdlog::spdlog
                      nlohmann_json::nlohmann_json pantilt_warnings)
add_dependencies(follow_tune follow_sim)

add_executable(follow_soak follow_soak.cc)
target_link_libraries(follow_soak PRIVATE pantilt_app_support CLI11::CLI11 spdlog::spdlog
                      nlohmann_json::nlohmann_json pantilt_warnings)
add_dependencies(follow_soak follow_sim)

# The deployed program: the robot layer and perception, never the simulator, the renderer or the
# emulator (its dry run starts dxl_bus_emulator and talks to it over a pty).
add_executable(follow_robot follow_robot.cc)
target_link_libraries(follow_robot PRIVATE pantilt::robot pantilt::perception pantilt_cli pantilt_variant
                      CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json pantilt_warnings)
add_dependencies(follow_robot dxl_bus_emulator)

# Offline tools a robot runs too: the robot layer, never the simulator.
add_executable(calibrate_tilt calibrate_tilt.cc)
target_link_libraries(calibrate_tilt PRIVATE pantilt::robot pantilt_cli CLI11::CLI11 spdlog::spdlog
                      nlohmann_json::nlohmann_json pantilt_warnings)

# Plot scripts travel with the programs so build/bin is self-contained.
foreach(script plot_follow.py plot_compare.py plot_tune.py)
  configure_file(${script} ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/${script} COPYONLY)
endforeach()

add_subdirectory(dxl)
add_subdirectory(faults)
add_subdirectory(perception)
