add_library(pantilt_sim
  src/closed_loop.cc
  src/dynamixel_actuation.cc
  src/lost_accounting.cc
  src/motor_model_actuation.cc
  src/person.cc
  src/scenario.cc
  src/scenario_generator.cc
  src/scenario_loader.cc
  src/sensor.cc
  src/simulator.cc
  src/vision_sensor.cc)
add_library(pantilt::sim ALIAS pantilt_sim)
target_include_directories(pantilt_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(pantilt_sim
  PUBLIC pantilt::models pantilt::control pantilt::drivers pantilt::drivers_emulator pantilt::robot
         pantilt::perception pantilt::renderer yaml-cpp
  PRIVATE nlohmann_json::nlohmann_json pantilt_warnings)
