pantilt_add_test_executable(perception_tests
  SOURCES detector_test.cc track_starter_test.cc flowtrack_test.cc frame_renderer_test.cc
    otb_metrics_test.cc mot_dev_set_test.cc tracker_config_test.cc appearance_model_test.cc
  LIBS pantilt::perception pantilt::renderer)
# The shipped fast NanoTrack graphs are what scripts/rewrite_onnx_speed.py makes (seconds).
add_test(NAME nanotrack_fast_graphs.reproducible
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fast_graphs_test.sh ${PROJECT_SOURCE_DIR})
