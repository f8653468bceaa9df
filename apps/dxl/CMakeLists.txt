add_executable(dxl_bus_emulator dxl_bus_emulator.cc)
target_link_libraries(dxl_bus_emulator PRIVATE pantilt::drivers_emulator pantilt_cli CLI11::CLI11 pantilt_warnings)

add_executable(dxl_tool dxl_tool.cc)
target_link_libraries(dxl_tool PRIVATE pantilt::drivers pantilt_cli CLI11::CLI11 pantilt_warnings)
