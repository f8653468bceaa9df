# Perception tools: follow_track, follow_eval, follow_bench.
find_package(nlohmann_json REQUIRED)

add_executable(follow_track follow_track.cc)
target_link_libraries(follow_track PRIVATE pantilt::perception pantilt_cli CLI11::CLI11
                      nlohmann_json::nlohmann_json pantilt_warnings)

add_executable(follow_eval follow_eval.cc)
target_link_libraries(follow_eval PRIVATE pantilt::perception pantilt_cli CLI11::CLI11
                      nlohmann_json::nlohmann_json pantilt_warnings)

add_executable(follow_bench follow_bench.cc real_bench.cc)
target_link_libraries(follow_bench PRIVATE pantilt::renderer pantilt_cli CLI11::CLI11
                      nlohmann_json::nlohmann_json pantilt_warnings)
