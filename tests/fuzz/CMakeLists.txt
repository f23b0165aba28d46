# libFuzzer targets (issue 6 part 4). Configure with the 'fuzz' preset: clang,
# every library built with -fsanitize=fuzzer-no-link,address,undefined; only
# the fuzz executables link libFuzzer's main (-fsanitize=fuzzer).
#
# Per target two ctests, label 'fuzz':
#   <t>          fuzzes for QFUSION_FUZZ_SECONDS (seed QFUSION_FUZZ_SEED) from corpus/<t> (read-only
#                seeds) into a fresh scratch corpus in the build tree;
#   <t>_replay   runs every input of regressions/<t> and corpus/<t> once.
# Any crash, sanitizer report, leak or timeout makes libFuzzer exit non-zero.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "QFUSION_FUZZ needs clang's libFuzzer: configure with --preset fuzz")
endif()

set(QFUSION_FUZZ_SECONDS 30 CACHE STRING "Seconds each fuzz target runs in its ctest")
# A fixed libFuzzer seed makes the test run repeatable (a finding in CI can be
# reproduced); 0 lets libFuzzer pick one. scripts/fuzz.sh explores with
# random seeds.
set(QFUSION_FUZZ_SEED 1 CACHE STRING "libFuzzer -seed for the ctest runs (0: random)")

# Every fuzz target, for the fuzz build preset (which builds only this): a
# new target cannot be left out of the build while its ctests expect it.
add_custom_target(qfusion-fuzzers)

function(qfusion_add_fuzzer name)
  cmake_parse_arguments(ARG "" "DICT" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  add_dependencies(qfusion-fuzzers ${name})
  target_link_libraries(${name} PRIVATE qfusion::warnings ${ARG_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)

  set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set(regress ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  set(scratch ${CMAKE_CURRENT_BINARY_DIR}/scratch/${name})
  set(artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts/${name})
  # -error_exitcode=1: libFuzzer's default (77) is the usual "skipped" code.
  set(opts -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 -error_exitcode=1 -artifact_prefix=${artifacts}/)
  if(ARG_DICT)
    list(APPEND opts -dict=${CMAKE_CURRENT_SOURCE_DIR}/${ARG_DICT})
  endif()

  # Fresh scratch corpus and artifact dirs: the repo corpus is never written.
  add_test(NAME ${name}_setup
           COMMAND ${CMAKE_COMMAND} -DSCRATCH=${scratch} -DARTIFACTS=${artifacts} -P ${CMAKE_CURRENT_SOURCE_DIR}/fresh_dirs.cmake)
  set_tests_properties(${name}_setup PROPERTIES LABELS fuzz FIXTURES_SETUP ${name}_dirs)

  add_test(NAME ${name}
           COMMAND ${name} ${opts} -seed=${QFUSION_FUZZ_SEED} -max_total_time=${QFUSION_FUZZ_SECONDS} ${scratch} ${seeds})
  math(EXPR limit "${QFUSION_FUZZ_SECONDS} + 120")
  set_tests_properties(${name} PROPERTIES LABELS fuzz FIXTURES_REQUIRED ${name}_dirs
                       TIMEOUT ${limit} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

  # -runs=0: execute each input of the given dirs once, no mutation.
  set(replay_dirs ${seeds})
  if(IS_DIRECTORY ${regress})
    list(PREPEND replay_dirs ${regress})
  endif()
  add_test(NAME ${name}_replay COMMAND ${name} ${opts} -runs=0 ${replay_dirs})
  set_tests_properties(${name}_replay PROPERTIES LABELS fuzz FIXTURES_REQUIRED ${name}_dirs
                       TIMEOUT 300 WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endfunction()

qfusion_add_fuzzer(fuzz_can_codec SOURCES fuzz_can_codec.cpp LIBS qfusion::protocol)
qfusion_add_fuzzer(fuzz_candump SOURCES fuzz_candump.cpp LIBS qfusion::protocol)
qfusion_add_fuzzer(fuzz_gpio_log SOURCES fuzz_gpio_log.cpp LIBS qfusion::protocol)
qfusion_add_fuzzer(fuzz_assembler SOURCES fuzz_assembler.cpp LIBS qfusion::protocol DICT assembler.dict)
qfusion_add_fuzzer(fuzz_config SOURCES fuzz_config.cpp LIBS qfusion::daemon_config DICT config.dict)
qfusion_add_fuzzer(fuzz_engine SOURCES fuzz_engine.cpp LIBS qfusion::core)
qfusion_add_fuzzer(fuzz_checkpoint SOURCES fuzz_checkpoint.cpp LIBS qfusion::core)
foreach(t fuzz_engine fuzz_checkpoint)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/tests/core ${PROJECT_SOURCE_DIR}/tests/support)
endforeach()
