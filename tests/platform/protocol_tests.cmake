# Protocol tests (wire codec, candump / edge logs, assembler, replay).
qfusion_add_test(platform_protocol_tests
  SOURCES test_can_codec.cpp test_logs.cpp test_assembler.cpp test_fuzz_regressions.cpp
  LIBS qfusion::protocol
  LABELS platform unit)

qfusion_add_test(platform_replay_tests
  SOURCES test_replay.cpp
  LIBS qfusion::protocol qfusion::sim qfusion_test_support
  LABELS platform integration)

qfusion_add_test(platform_dbc_tests
  SOURCES test_dbc.cpp
  LIBS qfusion::protocol
  LABELS platform unit)
target_compile_definitions(platform_dbc_tests PRIVATE
  QFUSION_DBC_FILE="${PROJECT_SOURCE_DIR}/platform/dbc/qfusion.dbc")

string(REPLACE ";" "|" _qf_emu "${CMAKE_CROSSCOMPILING_EMULATOR}")

# The DBC through cantools (skipped, exit 77, when cantools is not installed).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND AND TARGET qfusion-sim-record)
  # Python3_EXECUTABLE, not the imported target: CMake would run the host's
  # python under CMAKE_CROSSCOMPILING_EMULATOR; the emulator is for sim-record.
  add_test(NAME platform_dbc_cantools
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/dbc_cantools.py
                   --dbc ${PROJECT_SOURCE_DIR}/platform/dbc/qfusion.dbc
                   --sim-record $<TARGET_FILE:qfusion-sim-record>
                   --config ${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml
                   "--emulator=${_qf_emu}")
  set_tests_properties(platform_dbc_cantools PROPERTIES LABELS "platform;dbc" SKIP_RETURN_CODE 77)
endif()

# The host tools end to end: a simulated recording replays bit-identically.
if(TARGET qfusion-sim-record AND TARGET qfusion-replay)
  add_test(NAME platform_replay_tool
           COMMAND ${CMAKE_COMMAND}
                   -DSIM_RECORD=$<TARGET_FILE:qfusion-sim-record> -DREPLAY=$<TARGET_FILE:qfusion-replay>
                   "-DEMULATOR=${_qf_emu}"
                   -DCONFIG=${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/replay_tool
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/replay_tool_test.cmake)
  set_tests_properties(platform_replay_tool PROPERTIES LABELS "platform;integration")
endif()

# Allocation check (replaces the global allocator: its own binary).
qfusion_add_test(platform_protocol_alloc_tests
  SOURCES test_protocol_alloc.cpp ${PROJECT_SOURCE_DIR}/tests/support/counting_allocator.cpp
  LIBS qfusion::protocol
  LABELS platform unit)
