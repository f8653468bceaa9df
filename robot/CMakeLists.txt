add_library(pantilt_robot
  src/config_reader.cc
  src/controller_factory.cc
  src/dynamixel_robot.cc
  src/pipeline.cc
  src/robot_config.cc
  src/robot_loader.cc
  src/trace.cc)
add_library(pantilt::robot ALIAS pantilt_robot)
target_include_directories(pantilt_robot PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(pantilt_robot
  PUBLIC pantilt::models pantilt::control pantilt::drivers yaml-cpp nlohmann_json::nlohmann_json
  PRIVATE pantilt_warnings)
