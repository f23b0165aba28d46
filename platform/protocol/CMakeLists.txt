# The wire protocol: CAN frame codec, candump and GPIO edge logs, the event
# assembler shared by qfusiond and qfusion-replay, scenario recording.
add_library(qfusion_protocol STATIC
  src/can_codec.cpp    # reject reasons, CRC
  src/can_encode.cpp
  src/can_decode.cpp
  src/nav_codec.cpp
  src/candump.cpp
  src/gpio_log.cpp
  src/event_assembler.cpp
  src/output_stage.cpp
  src/recording.cpp
  src/recording_stream.cpp
  src/log_reader.cpp
  src/wire_feed.cpp
  src/replay.cpp
)
add_library(qfusion::protocol ALIAS qfusion_protocol)
target_include_directories(qfusion_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qfusion_protocol PUBLIC qfusion::core PRIVATE qfusion::warnings)
# Recordings pass 2 GiB (a day at 4 kHz): 64-bit file offsets on 32-bit ARM
# too, for reading and writing them (no off_t in the library's interface).
target_compile_definitions(qfusion_protocol PRIVATE _FILE_OFFSET_BITS=64)
