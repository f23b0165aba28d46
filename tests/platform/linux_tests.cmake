# Unit tests of platform/linux that run on any Linux kernel (no CAN, no GPIO
# needed): control-message parsing (also on a real UDP loopback socket with
# SO_TIMESTAMPING / SO_RXQ_OVFL), CAN FD datagram parsing and the MTU rule,
# clock mapping, the SPSC queue, bus state, batched receive and
# receive-buffer sizing, sized threads, the latency histogram, the helper
# threads idle (no polling). The kernel-stack tests are in tests/hil.
if(TARGET qfusion_linux)
  qfusion_add_test(linux_unit_tests
    SOURCES
      ${CMAKE_CURRENT_LIST_DIR}/linux_rx_meta_test.cpp
      ${CMAKE_CURRENT_LIST_DIR}/linux_clock_map_test.cpp
      ${CMAKE_CURRENT_LIST_DIR}/linux_spsc_queue_test.cpp
      ${CMAKE_CURRENT_LIST_DIR}/linux_bus_state_test.cpp
      ${CMAKE_CURRENT_LIST_DIR}/linux_devices_test.cpp
      ${CMAKE_CURRENT_LIST_DIR}/linux_can_fd_test.cpp
      ${CMAKE_CURRENT_LIST_DIR}/linux_batch_stamps_test.cpp
      ${CMAKE_CURRENT_LIST_DIR}/linux_rx_batch_test.cpp
      ${CMAKE_CURRENT_LIST_DIR}/linux_footprint_test.cpp
      ${CMAKE_CURRENT_LIST_DIR}/linux_idle_threads_test.cpp
    LIBS qfusion::linux
    LABELS "platform;linux")
endif()

# The decimated output through qfusiond (sim backend) and qfusion-replay, and
# qfusion-sim-feed's FD fault rule (tests/platform/decimation_tool_test.cmake).
if(TARGET qfusiond AND TARGET qfusion-replay AND TARGET qfusion-sim-feed)
  string(REPLACE ";" "|" _qf_emu_dec "${CMAKE_CROSSCOMPILING_EMULATOR}")
  add_test(NAME platform_decimation_tool
           COMMAND ${CMAKE_COMMAND} -DQFUSIOND=$<TARGET_FILE:qfusiond> -DREPLAY=$<TARGET_FILE:qfusion-replay>
                   -DFEED=$<TARGET_FILE:qfusion-sim-feed> "-DEMULATOR=${_qf_emu_dec}"
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/decimation_tool
                   -P ${CMAKE_CURRENT_LIST_DIR}/decimation_tool_test.cmake)
  set_tests_properties(platform_decimation_tool PROPERTIES LABELS "platform;integration")
endif()
