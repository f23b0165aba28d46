# EMULATOR ('|'-separated, cross builds): runs the target's programs (qemu-user).
# RECORD_ARGS ('|'-separated): more qfusion-sim-record options (--fd: CAN FD
# batch frames, which the recording must then hold).
string(REPLACE "|" ";" EMU "${EMULATOR}")
string(REPLACE "|" ";" REC_ARGS "${RECORD_ARGS}")
# qfusion-sim-record writes a recording and the frames a live run transmits;
# qfusion-replay must reproduce them (--expect) and write the same candump.
file(REMOVE_RECURSE ${WORK})
execute_process(COMMAND ${EMU} ${SIM_RECORD} --config ${CONFIG} --out ${WORK} --duration 40 --seed 3 --expect ${REC_ARGS}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "qfusion-sim-record failed: ${rc}")
endif()
if(RECORD_ARGS MATCHES "--fd")
  file(STRINGS ${WORK}/can.log fd_lines REGEX "##")
  list(LENGTH fd_lines n_fd)
  if(n_fd LESS 100)
    message(FATAL_ERROR "--fd recording holds ${n_fd} CAN FD lines")
  endif()
endif()
execute_process(COMMAND ${EMU} ${REPLAY} --config ${CONFIG} --candump ${WORK}/can.log --gpio ${WORK}/gpio.log
                        --out-candump ${WORK}/replay.log --csv ${WORK}/fused.csv --expect ${WORK}/out.log
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("${out}${err}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "qfusion-replay failed: ${rc}")
endif()
file(SHA256 ${WORK}/out.log a)
file(SHA256 ${WORK}/replay.log b)
if(NOT a STREQUAL b)
  message(FATAL_ERROR "replay.log differs from out.log")
endif()
# A hostile line in the log is reported and skipped; --strict fails on it.
file(READ ${WORK}/can.log can)
file(WRITE ${WORK}/bad.log "garbage line\n${can}")
execute_process(COMMAND ${EMU} ${REPLAY} --config ${CONFIG} --candump ${WORK}/bad.log --gpio ${WORK}/gpio.log --quiet
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT err MATCHES "line 1:")
  message(FATAL_ERROR "bad line not reported: ${rc} ${err}")
endif()
execute_process(COMMAND ${EMU} ${REPLAY} --config ${CONFIG} --candump ${WORK}/bad.log --gpio ${WORK}/gpio.log --strict --quiet
                RESULT_VARIABLE rc ERROR_QUIET)
if(NOT rc EQUAL 1)
  message(FATAL_ERROR "--strict did not fail on a bad line: ${rc}")
endif()
