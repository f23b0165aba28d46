# qfusiond's decimated output end to end (the sim backend: the daemon's own
# pipeline) and qfusion-replay: a 4 kHz session with [output] decimation = 20
# recorded by qfusiond must replay to the same frames (--expect), one fused
# frame per 20 samples; a replay with another decimation must not match.
# Also: qfusion-sim-feed refuses classic-frame faults for a CAN FD config.
# QFUSIOND, REPLAY, FEED, WORK; EMULATOR ('|'-separated) for cross builds.
string(REPLACE "|" ";" EMU "${EMULATOR}")
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
set(base "backend = \"sim\"\n[engine.classical]\nrate_hz = 4000.0\nwhite_sigma = 6.26e-3\n[sim]\nseed = 5\n")
file(WRITE ${WORK}/d20.toml "${base}[output]\ndecimation = 20\n")
file(WRITE ${WORK}/d19.toml "${base}[output]\ndecimation = 19\n")
execute_process(COMMAND ${EMU} ${QFUSIOND} --config ${WORK}/d20.toml --pacing 0 --print none --duration 10
                        --record ${WORK}/rec
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "qfusiond --backend sim failed: ${rc}\n${out}${err}")
endif()
file(STRINGS ${WORK}/rec/out.log fused REGEX " 200#")
list(LENGTH fused n)
if(NOT n EQUAL 2000)  # 10 s x 4000 Hz / 20
  message(FATAL_ERROR "${n} fused frames in out.log, expected 2000 (10 s at 4 kHz / 20)")
endif()
execute_process(COMMAND ${EMU} ${REPLAY} --config ${WORK}/d20.toml --candump ${WORK}/rec/can.log
                        --gpio ${WORK}/rec/gpio.log --expect ${WORK}/rec/out.log
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "frames identical" OR NOT out MATCHES "decimation 20")
  message(FATAL_ERROR "decimated replay differs: ${rc}\n${out}${err}")
endif()
execute_process(COMMAND ${EMU} ${REPLAY} --config ${WORK}/d19.toml --candump ${WORK}/rec/can.log
                        --gpio ${WORK}/rec/gpio.log --expect ${WORK}/rec/out.log --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "MISMATCH")
  message(FATAL_ERROR "a replay with decimation 19 matched the decimation-20 session: ${rc}\n${out}${err}")
endif()
file(WRITE ${WORK}/fd.toml "[can]\nfd = true\n")
execute_process(COMMAND ${EMU} ${FEED} --config ${WORK}/fd.toml --fault bad-crc@5
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "classic-frame faults")
  message(FATAL_ERROR "qfusion-sim-feed took a classic-frame fault with can.fd: ${rc}\n${out}${err}")
endif()
message("decimated session: ${n} fused frames, replay identical, decimation 19 refused, FD fault refused")
