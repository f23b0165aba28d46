# Platform tests: wire protocol, logs, assembler, configuration, replay, DBC.
qfusion_add_test(platform_protocol_tests
  SOURCES test_can_codec.cpp
  LIBS qfusion::protocol
  LABELS platform unit)
