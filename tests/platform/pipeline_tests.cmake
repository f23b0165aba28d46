# The pipeline's own parts (platform/pipeline): the fused-output decimation,
# live (Pipeline) against replay (Replayer + ReplayDecimation).
qfusion_add_test(platform_pipeline_tests
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_output_decimation.cpp ${CMAKE_CURRENT_LIST_DIR}/test_nav_replay.cpp
  LIBS qfusion::pipeline qfusion::protocol qfusion::sim_model qfusion_test_support
  LABELS "platform;integration")
