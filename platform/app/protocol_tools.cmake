# qfusion-replay and qfusion-sim-record (protocol side), included from
# platform/app/CMakeLists.txt. Host tools: no Linux backend needed.
find_package(CLI11 CONFIG REQUIRED)

add_executable(qfusion-replay ${CMAKE_CURRENT_LIST_DIR}/qfusion_replay.cpp ${CMAKE_CURRENT_LIST_DIR}/replay_expect.cpp
               ${CMAKE_CURRENT_LIST_DIR}/replay_plot.cpp)
target_link_libraries(qfusion-replay PRIVATE qfusion::pipeline qfusion::protocol qfusion::smoother qfusion_app_config CLI11::CLI11
                      qfusion::warnings)
target_compile_definitions(qfusion-replay PRIVATE _FILE_OFFSET_BITS=64  # --csv of a long session passes 2 GiB
                           QFUSION_PLOT_SESSION_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/plot_session.py")

add_executable(qfusion-sim-record ${CMAKE_CURRENT_LIST_DIR}/qfusion_sim_record.cpp)
target_link_libraries(qfusion-sim-record PRIVATE qfusion::protocol qfusion::daemon_sim qfusion_app_config CLI11::CLI11
                      qfusion::warnings)
