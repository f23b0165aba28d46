# The command-line tools at the boundary: arguments and output paths a lab
# user gets wrong must be refused at start, with a message, never run on
# defaults or fail silently after the run. CASE selects one check; EMULATOR
# ('|'-separated, cross builds) runs the target's programs.
string(REPLACE "|" ";" EMU "${EMULATOR}")
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})

# run(<out var prefix> args...): rc, stdout, stderr of one program run.
macro(run prefix)
  execute_process(COMMAND ${EMU} ${ARGN} RESULT_VARIABLE ${prefix}_rc OUTPUT_VARIABLE ${prefix}_out
                  ERROR_VARIABLE ${prefix}_err TIMEOUT 60)
  message("${ARGN}\n  -> ${${prefix}_rc}\n${${prefix}_out}${${prefix}_err}")
endmacro()

# expect_refused(<prefix> <rc> <stderr regex>): refused, said why, did not run.
macro(expect_refused prefix code regex)
  if(NOT "${${prefix}_rc}" STREQUAL "${code}")
    message(FATAL_ERROR "expected exit ${code}, got '${${prefix}_rc}'")
  endif()
  if(NOT "${${prefix}_err}" MATCHES "${regex}")
    message(FATAL_ERROR "no message matching '${regex}' on stderr")
  endif()
  if("${${prefix}_out}" MATCHES "summary:")
    message(FATAL_ERROR "the run went ahead (summary printed) instead of being refused at start")
  endif()
endmacro()

set(DAEMON_ARGS --pacing 0 --print none)

if(CASE STREQUAL "config_dir")
  # A directory as --config: refused (it used to run on the built-in defaults).
  run(d ${QFUSIOND} --config ${WORK} --duration 0.5 ${DAEMON_ARGS})
  expect_refused(d 2 "directory")
  run(f ${SIM_FEED} --config ${WORK} --duration 1)
  expect_refused(f 2 "directory")
elseif(CASE STREQUAL "stats_path")
  # An unwritable --stats: refused at start with the path and the reason.
  run(d ${QFUSIOND} --config ${CONFIG} --duration 0.5 ${DAEMON_ARGS} --stats ${WORK}/no-such-dir/stats.txt)
  expect_refused(d 2 "cannot write --stats ${WORK}/no-such-dir/stats.txt: ")
  run(d ${QFUSIOND} --config ${CONFIG} --duration 0.5 ${DAEMON_ARGS} --stats ${WORK})
  expect_refused(d 2 "cannot write --stats ${WORK}: ")
  # A writable one gets the counters, the readout resync's among them.
  run(d ${QFUSIOND} --config ${CONFIG} --duration 0.5 ${DAEMON_ARGS} --stats ${WORK}/stats.txt)
  if(NOT d_rc EQUAL 0)
    message(FATAL_ERROR "a run with a writable --stats failed: ${d_rc}")
  endif()
  file(READ ${WORK}/stats.txt stats)
  if(NOT stats MATCHES "fused_sent 101\n" OR NOT stats MATCHES "trigger_resyncs 0\n")
    message(FATAL_ERROR "stats file incomplete:\n${stats}")
  endif()
elseif(CASE STREQUAL "duration")
  # Negative and non-finite durations are refused; fractions are kept and printed.
  foreach(bad -1 -0.5 nan inf)
    run(d ${QFUSIOND} --config ${CONFIG} --duration ${bad} ${DAEMON_ARGS})
    expect_refused(d 2 "--duration")
  endforeach()
  run(r ${SIM_RECORD} --config ${CONFIG} --out ${WORK}/rec --duration -1)
  expect_refused(r 2 "--duration -1: must be")
  run(f ${SIM_FEED} --config ${CONFIG} --duration -1)
  expect_refused(f 2 "--duration -1: must be")
  # A fault spec that is not a number is refused by name (it once threw
  # std::invalid_argument out of main).
  run(f ${SIM_FEED} --config ${CONFIG} --fault late-edge@x:650)
  expect_refused(f 2 "late-edge@x:650: the index after '@' must be a whole number")
  run(f ${SIM_FEED} --config ${CONFIG} --fault late-edge@4:soon)
  expect_refused(f 2 "late-edge@4:soon: the value after ':' must be a whole number")
  run(d ${QFUSIOND} --config ${CONFIG} --duration 0.5 ${DAEMON_ARGS})
  if(NOT d_rc EQUAL 0 OR NOT d_err MATCHES "sim backend, 0.5 s scenario" OR NOT d_out MATCHES "101 fused outputs")
    message(FATAL_ERROR "--duration 0.5 not run or not announced as 0.5 s")
  endif()
elseif(CASE STREQUAL "replay_nothing")
  # A replay that accepts no frame says so (also with --quiet) and exits 3.
  file(WRITE ${WORK}/empty.log "")
  file(WRITE ${WORK}/other.log "(1.000000) vcan0 555#0011223344556677\n(1.005000) vcan0 123#00\n")
  foreach(log empty.log other.log)
    run(r ${REPLAY} --config ${CONFIG} --candump ${WORK}/${log} --quiet)
    if(NOT r_rc EQUAL 3 OR NOT r_err MATCHES "no frame accepted")
      message(FATAL_ERROR "replay of ${log}: expected exit 3 and a warning, got ${r_rc}")
    endif()
  endforeach()
  # One good frame is enough to count as a replay.
  run(s ${SIM_RECORD} --config ${CONFIG} --out ${WORK}/rec --duration 2)
  run(r ${REPLAY} --config ${CONFIG} --candump ${WORK}/rec/can.log --gpio ${WORK}/rec/gpio.log --quiet)
  if(NOT r_rc EQUAL 0 OR r_err MATCHES "no frame accepted")
    message(FATAL_ERROR "replay of a good recording: ${r_rc}")
  endif()
else()
  message(FATAL_ERROR "unknown CASE '${CASE}'")
endif()
