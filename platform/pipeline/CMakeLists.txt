# The data path both backends share (library qfusion_pipeline): assembler ->
# engine -> output stage -> recording -> counters. A backend brings the
# events, the clock and the wire; see include/qfusion/pipeline/pipeline.hpp.
# The fused-output decimation (fused_decimator.hpp) is shared with
# qfusion-replay (replay_decimation.hpp).
add_library(qfusion_pipeline STATIC src/pipeline.cpp src/replay_decimation.cpp src/nav_stats.cpp)
add_library(qfusion::pipeline ALIAS qfusion_pipeline)
target_include_directories(qfusion_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qfusion_pipeline PUBLIC qfusion::protocol qfusion::core PRIVATE qfusion::warnings)
