# qfusion-monitor (platform/monitor): the model's unit tests and the program
# in a real terminal under tmux.
if(TARGET qfusion_monitor)
  qfusion_add_test(platform_monitor_tests
    SOURCES test_monitor_state.cpp
    LIBS qfusion::monitor
    LABELS platform unit)
endif()
