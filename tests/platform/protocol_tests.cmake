# Protocol tests (wire codec, candump / edge logs, assembler, replay).
qfusion_add_test(platform_protocol_tests
  SOURCES test_can_codec_frame.cpp test_can_codec_classical.cpp test_can_codec_batch.cpp test_can_codec_readout.cpp
          test_can_codec_rejects.cpp test_can_codec_readback.cpp test_nav_codec.cpp test_logs.cpp test_candump_fd.cpp test_assembler.cpp test_assembler_batch.cpp test_fuzz_regressions.cpp
  LIBS qfusion::protocol
  LABELS platform unit)

qfusion_add_test(platform_replay_tests
  SOURCES test_replay.cpp test_recording_stream.cpp
  LIBS qfusion::pipeline qfusion::protocol qfusion::sim_model qfusion_test_support
  LABELS platform integration)

qfusion_add_test(platform_dbc_tests
  SOURCES test_dbc.cpp
  LIBS qfusion::protocol
  LABELS platform unit)
target_compile_definitions(platform_dbc_tests PRIVATE
  QFUSION_DBC_FILE="${PROJECT_SOURCE_DIR}/platform/dbc/qfusion.dbc")

string(REPLACE ";" "|" _qf_emu "${CMAKE_CROSSCOMPILING_EMULATOR}")

# The DBC read by canmatrix (python3-canmatrix), an independent DBC reader,
# against sessions the codec encoded. A python first on PATH (pyenv, a venv)
# may not see Debian's dist-packages: take the first one that imports
# canmatrix. Without one the script reports it and exits 77 (CI=true: 1).
find_package(Python3 COMPONENTS Interpreter)
set(_qf_dbc_python "")
foreach(_py IN ITEMS "${Python3_EXECUTABLE}" /usr/bin/python3)
  if(NOT _qf_dbc_python AND _py AND EXISTS "${_py}")
    execute_process(COMMAND "${_py}" -c "import canmatrix" RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_QUIET)
    if(_rc EQUAL 0)
      set(_qf_dbc_python "${_py}")
    endif()
  endif()
endforeach()
if(NOT _qf_dbc_python AND Python3_Interpreter_FOUND)
  set(_qf_dbc_python "${Python3_EXECUTABLE}")
endif()
if(TARGET qfusion-sim-record AND TARGET qfusion-replay)
  if(_qf_dbc_python)
    # The interpreter's path, not the imported target: CMake would run the
    # host's python under CMAKE_CROSSCOMPILING_EMULATOR; the emulator is for
    # the tools.
    add_test(NAME platform_dbc_canmatrix
             COMMAND ${_qf_dbc_python} ${CMAKE_CURRENT_SOURCE_DIR}/dbc_canmatrix.py
                     --dbc ${PROJECT_SOURCE_DIR}/platform/dbc/qfusion.dbc
                     --sim-record $<TARGET_FILE:qfusion-sim-record> --replay $<TARGET_FILE:qfusion-replay>
                     --config ${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml
                     "--emulator=${_qf_emu}")
  else()
    add_test(NAME platform_dbc_canmatrix
             COMMAND sh -c "echo 'no python3 found at configure time'; [ \"$CI\" = true ] && exit 1; exit 77")
  endif()
  set_tests_properties(platform_dbc_canmatrix PROPERTIES LABELS "platform;dbc" SKIP_RETURN_CODE 77)
  if(_qf_dbc_python)
    # The navigation frames and the reset command (docs/navigation-frames.md).
    add_test(NAME platform_dbc_canmatrix_nav
             COMMAND ${_qf_dbc_python} ${CMAKE_CURRENT_SOURCE_DIR}/dbc_canmatrix_nav.py
                     --dbc ${PROJECT_SOURCE_DIR}/platform/dbc/qfusion.dbc
                     --sim-record $<TARGET_FILE:qfusion-sim-record> --replay $<TARGET_FILE:qfusion-replay>
                     --config ${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml
                     "--emulator=${_qf_emu}")
    set_tests_properties(platform_dbc_canmatrix_nav PROPERTIES LABELS "platform;dbc" SKIP_RETURN_CODE 77)
  endif()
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
  # The same with the classical samples in CAN FD batch frames.
  add_test(NAME platform_replay_tool_fd
           COMMAND ${CMAKE_COMMAND}
                   -DSIM_RECORD=$<TARGET_FILE:qfusion-sim-record> -DREPLAY=$<TARGET_FILE:qfusion-replay>
                   "-DEMULATOR=${_qf_emu}" "-DRECORD_ARGS=--fd|--batch|8"
                   -DCONFIG=${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/replay_tool_fd
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/replay_tool_test.cmake)
  set_tests_properties(platform_replay_tool_fd PROPERTIES LABELS "platform;integration")
  # Written CAN FD lines read by can-utils (log2asc, asc2log) frame for frame.
  if(_qf_dbc_python)
    add_test(NAME platform_candump_fd_canutils
             COMMAND ${_qf_dbc_python} ${CMAKE_CURRENT_SOURCE_DIR}/candump_fd_canutils.py
                     --sim-record $<TARGET_FILE:qfusion-sim-record>
                     --config ${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml "--emulator=${_qf_emu}")
    set_tests_properties(platform_candump_fd_canutils PROPERTIES LABELS "platform;integration" SKIP_RETURN_CODE 77)
  endif()
  # Replay in bounded memory: streamed outputs byte-identical to the loaded
  # path's, peak RSS independent of the length, a 2 h recording under a
  # 32 MiB address-space limit (tests/platform/replay_memory_test.py). Native
  # only (qemu-user's RSS is the emulator's); ASan: the memory part is skipped.
  if(NOT CMAKE_CROSSCOMPILING AND Python3_Interpreter_FOUND)
    set(_qf_sanitized 0)
    if(QFUSION_SANITIZE OR CMAKE_CXX_FLAGS MATCHES "sanitize=address")
      set(_qf_sanitized 1)
    endif()
    add_test(NAME platform_replay_memory
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/replay_memory_test.py
                     --replay $<TARGET_FILE:qfusion-replay> --record $<TARGET_FILE:qfusion-sim-record>
                     --config ${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml
                     --work ${CMAKE_CURRENT_BINARY_DIR}/replay_memory --sanitized ${_qf_sanitized})
    set_tests_properties(platform_replay_memory PROPERTIES LABELS "platform;integration" TIMEOUT 180)
    # The session plot (qfusion-replay --plot, scripts/plot_session.py).
    add_test(NAME platform_replay_plot
             COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/replay_plot_test.py
                     --replay $<TARGET_FILE:qfusion-replay> --record $<TARGET_FILE:qfusion-sim-record>
                     --config ${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml
                     --script ${PROJECT_SOURCE_DIR}/scripts/plot_session.py
                     --work ${CMAKE_CURRENT_BINARY_DIR}/replay_plot)
    set_tests_properties(platform_replay_plot PROPERTIES LABELS "platform;integration" TIMEOUT 120)
  endif()
endif()

# Allocation check (replaces the global allocator: its own binary).
qfusion_add_test(platform_protocol_alloc_tests
  SOURCES test_protocol_alloc.cpp ${PROJECT_SOURCE_DIR}/tests/support/counting_allocator.cpp
  LIBS qfusion::protocol
  LABELS platform unit)
