# The simulated backend of qfusiond (library qfusion_platform_sim): a
# sim::Scenario from the daemon's [sim] section, as wire frames and edges
# through the shared pipeline, on a virtual clock. The peer of platform/linux.
add_library(qfusion_platform_sim STATIC src/sim_backend.cpp)
add_library(qfusion::platform_sim ALIAS qfusion_platform_sim)
target_include_directories(qfusion_platform_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qfusion_platform_sim
  PUBLIC qfusion::pipeline qfusion::daemon_config qfusion::sim_model
  PRIVATE qfusion::daemon_sim qfusion::warnings)
