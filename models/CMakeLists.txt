add_library(pantilt_models
  src/body.cc
  src/camera.cc
  src/data_paths.cc
  src/frames.cc
  src/motor_model.cc)
add_library(pantilt::models ALIAS pantilt_models)
target_include_directories(pantilt_models PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(pantilt_models
  PUBLIC Eigen3::Eigen
  PRIVATE pantilt_warnings)
include(GNUInstallDirs)
# The install prefix's data folder, the last place models::FindDataDirectory looks.
target_compile_definitions(pantilt_models PRIVATE
  PANTILT_INSTALL_DATADIR="${CMAKE_INSTALL_FULL_DATADIR}/pantilt_follow")
