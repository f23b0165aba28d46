# The programs: qfusiond (the daemon), qfusion-sim-feed (the HIL feeder) and
# qfusion-replay (offline replay of recordings).
find_package(CLI11 CONFIG REQUIRED)

# The programs' shared "load the config or report" preamble.
add_library(qfusion_app_config STATIC load_config.cpp)
target_include_directories(qfusion_app_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qfusion_app_config PUBLIC qfusion::daemon_config PRIVATE qfusion::warnings)

# --- qfusiond and qfusion-sim-feed (Linux backend side) ---------------------
if(TARGET qfusion_linux)
  add_executable(qfusiond qfusiond.cpp)
  target_link_libraries(qfusiond PRIVATE qfusion::linux qfusion::platform_sim qfusion_app_config CLI11::CLI11
                        qfusion::warnings)
  target_compile_definitions(qfusiond PRIVATE QFUSION_VERSION="${PROJECT_VERSION}")

  add_executable(qfusion-sim-feed qfusion_sim_feed.cpp sim_feed_faults.cpp)
  target_link_libraries(qfusion-sim-feed PRIVATE qfusion::linux qfusion::daemon_sim qfusion_app_config CLI11::CLI11
                        qfusion::warnings)
endif()

# --- qfusion-replay and qfusion-sim-record (protocol side) -----------------
include(${CMAKE_CURRENT_SOURCE_DIR}/protocol_tools.cmake OPTIONAL)

# --- qfusion-monitor (terminal view of the output frames; needs ncurses) ----
if(TARGET qfusion_monitor_view)
  add_executable(qfusion-monitor qfusion_monitor.cpp)
  target_link_libraries(qfusion-monitor PRIVATE qfusion::monitor qfusion::monitor_view qfusion_app_config CLI11::CLI11
                        qfusion::warnings)
endif()
