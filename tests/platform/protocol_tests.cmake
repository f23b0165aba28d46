# Protocol tests (wire codec, candump / edge logs, assembler, replay).
qfusion_add_test(platform_protocol_tests
  SOURCES test_can_codec.cpp test_logs.cpp test_assembler.cpp
  LIBS qfusion::protocol
  LABELS platform unit)

qfusion_add_test(platform_replay_tests
  SOURCES test_replay.cpp
  LIBS qfusion::protocol qfusion::sim qfusion_test_support
  LABELS platform integration)
