add_library(pantilt_control
  src/command_limiter.cc
  src/latency_compensation.cc
  src/servo_law.cc)
add_library(pantilt::control ALIAS pantilt_control)
target_include_directories(pantilt_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(pantilt_control
  PUBLIC pantilt::models
  PRIVATE pantilt_warnings)

# MPC (Ipopt and Ceres backends)
find_package(PkgConfig REQUIRED)
# GLOBAL so tests and benches can name the target; its cflags carry HAVE_CSTDDEF.
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET GLOBAL ipopt)
target_sources(pantilt_control PRIVATE
  src/mpc_problem.cc
  src/mpc_ocp.cc
  src/mpc_solver.cc
  src/mpc_multiple_shooting.cc
  src/mpc_ipopt.cc
  src/mpc_ceres.cc
  src/mpc_controller.cc)
target_link_libraries(pantilt_control
  PUBLIC Ceres::ceres
  PRIVATE PkgConfig::IPOPT)

# Estimators (issue 7)
target_sources(pantilt_control PRIVATE
  src/estimation/estimating_controller.cc
  src/estimation/person_predictor.cc
  src/estimation/image_drift_estimator.cc
  src/estimation/person_height_estimator.cc
  src/estimation/tilt_calibration.cc
  src/internal/solver_logging.cc)
target_include_directories(pantilt_control PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(pantilt_control PUBLIC Ceres::ceres PRIVATE spdlog::spdlog)
