# qfusion-monitor (platform/monitor): the model's unit tests and the program
# in a real terminal under tmux.
if(TARGET qfusion_monitor)
  qfusion_add_test(platform_monitor_tests
    SOURCES test_monitor_state.cpp
    LIBS qfusion::monitor
    LABELS platform unit)
endif()

# The program under tmux against a replayed recording (monitor_tmux_test.sh).
if(TARGET qfusion-monitor AND TARGET qfusion-sim-record AND TARGET qfusion-replay AND NOT CMAKE_CROSSCOMPILING)
  find_package(Python3 COMPONENTS Interpreter)
  add_test(NAME platform_monitor_tmux
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/monitor_tmux_test.sh $<TARGET_FILE:qfusion-monitor>
                   $<TARGET_FILE:qfusion-sim-record> $<TARGET_FILE:qfusion-replay>
                   ${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml ${CMAKE_CURRENT_BINARY_DIR}/monitor_tmux)
  set_tests_properties(platform_monitor_tmux PROPERTIES LABELS "platform;integration" SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()
