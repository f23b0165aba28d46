# Bit-identical core across architectures (issue 5): the same input log,
# replayed by the native x86-64 qfusion-replay and by the cross-built one
# under qemu-user, gives byte-identical outputs (output candump, fused CSV,
# shot CSV, summary text). Also the simulator: qfusion-sim-record and
# `qfusion-sim run` on both sides write identical files.
#
# No committed golden hash: the reference is whatever the native build at
# QFUSION_REFERENCE_BUILD computes from the same sources.
#
# CAN FD (part 5): the simulator's batch-frame recording on both sides, the
# committed FD recording FD_RECORDING (fd_recording/, made by the command in
# its README) and a faulty copy of it replayed on both sides.
#
# -D: REF_REPLAY REF_RECORD REF_SIM (native), REPLAY RECORD SIM (target),
#     EMULATOR ('|'-separated), CONFIG, WORK, FD_RECORDING
foreach(v REF_REPLAY REF_RECORD REF_SIM)
  if(NOT EXISTS "${${v}}")
    message(FATAL_ERROR
      "reference binary missing: ${${v}}\n"
      "This test compares the cross build against a native build of the same sources. "
      "Build it first (cmake --preset host && cmake --build --preset host), or point "
      "QFUSION_REFERENCE_BUILD at another native build tree.")
  endif()
endforeach()
string(REPLACE "|" ";" emu "${EMULATOR}")

file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/native ${WORK}/target)

# run(SIDE NAME args...): runs the native (SIDE=native) or the target binary
# in WORK/SIDE; stdout+stderr go to WORK/SIDE/NAME.txt.
function(run side name exe)
  if(side STREQUAL "target")
    set(cmd ${emu} ${exe})
  else()
    set(cmd ${exe})
  endif()
  execute_process(COMMAND ${cmd} ${ARGN} WORKING_DIRECTORY ${WORK}/${side}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  file(WRITE ${WORK}/${side}/${name}.txt "${out}${err}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${side} ${name} failed (${rc}): ${cmd} ${ARGN}\n${out}${err}")
  endif()
endfunction()

function(same file)
  file(SHA256 ${WORK}/native/${file} a)
  file(SHA256 ${WORK}/target/${file} b)
  file(SIZE ${WORK}/native/${file} n)
  if(n EQUAL 0)
    message(FATAL_ERROR "${file} is empty: nothing was compared")
  endif()
  if(NOT a STREQUAL b)
    execute_process(COMMAND diff ${WORK}/native/${file} ${WORK}/target/${file} OUTPUT_VARIABLE d)
    string(SUBSTRING "${d}" 0 2000 d)
    message(FATAL_ERROR "${file} differs between x86-64 and the target:\n${d}")
  endif()
  message(STATUS "identical: ${file} (${n} bytes, sha256 ${a})")
endfunction()

# 1. The simulator on both sides: the same recording, bit for bit.
foreach(side native target)
  if(side STREQUAL "native")
    set(exe ${REF_RECORD})
  else()
    set(exe ${RECORD})
  endif()
  run(${side} record ${exe} --config ${CONFIG} --out rec --seed 11)
endforeach()
same(rec/can.log)
same(rec/gpio.log)

# 2. Faults added to the native recording (the same file goes to both sides).
# The edge log places each edge after a count of frames (frames_before), so
# frames are altered in place, never removed: every 97th frame gets a bad
# CRC, one channel-0 readout (0x110) moves to an unknown id, one classical
# frame repeats its predecessor, one unparsable line is added; one trigger
# edge is removed and a glitch edge added 30 ms after another.
file(STRINGS ${WORK}/native/rec/can.log can)
set(out "")
set(i 0)
set(moved_readout FALSE)
set(prev "")
foreach(line IN LISTS can)
  math(EXPR i "${i} + 1")
  math(EXPR m "${i} % 97")
  if(m EQUAL 0 AND line MATCHES "^(.*#[0-9A-F]*)([0-9A-F])$")
    # The last hex digit is in the CRC byte: change it.
    if(CMAKE_MATCH_2 STREQUAL "0")
      set(line "${CMAKE_MATCH_1}1")
    else()
      set(line "${CMAKE_MATCH_1}0")
    endif()
  elseif(NOT moved_readout AND i GREATER 3000 AND line MATCHES "^(.*) 110#(.*)$")
    set(line "${CMAKE_MATCH_1} 123#${CMAKE_MATCH_2}")
    set(moved_readout TRUE)
  elseif(i EQUAL 1500 AND prev MATCHES " 100#" AND line MATCHES " 100#")
    string(REGEX REPLACE "^(\\([0-9.]+\\)) " "" rest "${prev}")
    string(REGEX MATCH "^\\([0-9.]+\\)" stamp "${line}")
    set(line "${stamp} ${rest}")
  endif()
  string(APPEND out "${line}\n")
  if(i EQUAL 2500)
    string(APPEND out "(12.5) vcan0 10Z#0011\n")
  endif()
  set(prev "${line}")
endforeach()
if(NOT moved_readout)
  message(FATAL_ERROR "the recording has no channel-0 readout (0x110) to alter")
endif()
file(STRINGS ${WORK}/native/rec/gpio.log gpio)
set(gout "")
set(e 0)
foreach(line IN LISTS gpio)
  if(line MATCHES "^([0-9]+) (.*) rising (.*)$")
    math(EXPR e "${e} + 1")
    if(e EQUAL 40)
      continue()
    endif()
    string(APPEND gout "${line}\n")
    if(e EQUAL 20)
      math(EXPR t "${CMAKE_MATCH_1} + 30000000")
      string(APPEND gout "${t} ${CMAKE_MATCH_2} rising ${CMAKE_MATCH_3}\n")
    endif()
  else()
    string(APPEND gout "${line}\n")
  endif()
endforeach()
foreach(side native target)
  file(WRITE ${WORK}/${side}/faulty_can.log "${out}")
  file(WRITE ${WORK}/${side}/faulty_gpio.log "${gout}")
endforeach()

# 3. Replay on both sides, clean and faulty.
foreach(side native target)
  if(side STREQUAL "native")
    set(exe ${REF_REPLAY})
  else()
    set(exe ${REPLAY})
  endif()
  run(${side} replay ${exe} --config ${CONFIG} --candump ${WORK}/native/rec/can.log
      --gpio ${WORK}/native/rec/gpio.log --out-candump out.log --csv fused.csv)
  run(${side} replay_faulty ${exe} --config ${CONFIG} --candump faulty_can.log --gpio faulty_gpio.log
      --out-candump out_faulty.log --csv fused_faulty.csv)
endforeach()
foreach(f out.log fused.csv fused.csv.shots.csv replay.txt
          out_faulty.log fused_faulty.csv fused_faulty.csv.shots.csv replay_faulty.txt)
  same(${f})
endforeach()
# The faults must have reached the engine (else this compares nothing new).
file(READ ${WORK}/native/replay_faulty.txt summary)
if(NOT summary MATCHES "1 bad lines" OR NOT summary MATCHES "unknown_id 1 "
   OR summary MATCHES "bad_crc 0 " OR NOT summary MATCHES "glitches 1 "
   OR NOT summary MATCHES "missing 1")
  message(FATAL_ERROR "the faults did not show in the replay summary:\n${summary}")
endif()

# 4. qfusion-sim run (truth, sensors, engine and the classical-only
# navigation), every 200 Hz sample in the CSV.
foreach(side native target)
  if(side STREQUAL "native")
    set(exe ${REF_SIM})
  else()
    set(exe ${SIM})
  endif()
  run(${side} sim ${exe} run --seed 5 --duration 120 --channels 2 --scale-factor-ppm 150
      --estimate-scale-factor --csv sim.csv --quiet)
endforeach()
same(sim.csv)
same(sim.csv.shots.csv)

# 5. CAN FD batch frames: recorded on both sides, then the native recording,
# the committed one and a faulty copy of the committed one replayed on both.
if(NOT IS_DIRECTORY "${FD_RECORDING}")
  message(FATAL_ERROR "FD_RECORDING (the committed CAN FD recording) missing: ${FD_RECORDING}")
endif()
foreach(side native target)
  if(side STREQUAL "native")
    set(exe ${REF_RECORD})
  else()
    set(exe ${RECORD})
  endif()
  run(${side} record_fd ${exe} --config ${CONFIG} --out rec_fd --seed 11 --duration 60 --fd --batch 8)
endforeach()
same(rec_fd/can.log)
same(rec_fd/gpio.log)
file(STRINGS ${FD_RECORDING}/can.log fdc)
set(fout "")
set(i 0)
foreach(line IN LISTS fdc)
  math(EXPR i "${i} + 1")
  math(EXPR m "${i} % 13")
  if(m EQUAL 0 AND line MATCHES "^(.*##[0-9A-F]*)([0-9A-F])$")  # the CRC's last digit
    if(CMAKE_MATCH_2 STREQUAL "0")
      set(line "${CMAKE_MATCH_1}1")
    else()
      set(line "${CMAKE_MATCH_1}0")
    endif()
  endif()
  string(APPEND fout "${line}\n")
endforeach()
foreach(side native target)
  file(WRITE ${WORK}/${side}/faulty_fd_can.log "${fout}")
endforeach()
foreach(side native target)
  if(side STREQUAL "native")
    set(exe ${REF_REPLAY})
  else()
    set(exe ${REPLAY})
  endif()
  run(${side} replay_fd ${exe} --config ${CONFIG} --candump ${WORK}/native/rec_fd/can.log
      --gpio ${WORK}/native/rec_fd/gpio.log --out-candump out_fd.log --csv fused_fd.csv)
  run(${side} replay_fd_committed ${exe} --config ${CONFIG} --candump ${FD_RECORDING}/can.log
      --gpio ${FD_RECORDING}/gpio.log --out-candump out_fdc.log --csv fused_fdc.csv)
  run(${side} replay_fd_faulty ${exe} --config ${CONFIG} --candump faulty_fd_can.log
      --gpio ${FD_RECORDING}/gpio.log --out-candump out_fdf.log --csv fused_fdf.csv)
endforeach()
foreach(f out_fd.log fused_fd.csv fused_fd.csv.shots.csv replay_fd.txt
          out_fdc.log fused_fdc.csv fused_fdc.csv.shots.csv replay_fd_committed.txt
          out_fdf.log fused_fdf.csv fused_fdf.csv.shots.csv replay_fd_faulty.txt)
  same(${f})
endforeach()
# The batch frames must have been decoded (and the faulty ones rejected).
file(READ ${WORK}/native/replay_fd_committed.txt summary)
if(summary MATCHES "batch_frames 0 " OR NOT summary MATCHES "bad_crc 0 ")
  message(FATAL_ERROR "the committed FD recording did not replay as batch frames:\n${summary}")
endif()
file(READ ${WORK}/native/replay_fd_faulty.txt summary)
if(summary MATCHES "bad_crc 0 ")
  message(FATAL_ERROR "the faulty FD recording's CRC errors did not show:\n${summary}")
endif()
