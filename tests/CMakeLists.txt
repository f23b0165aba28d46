# Catch2 2.13 (Debian's single header) with our own main, so the same test
# binaries build for ARM and run under qemu-user.
find_package(Catch2 2.13 REQUIRED)
include(Catch)

add_library(qfusion_catch_main STATIC catch_main.cpp)
target_link_libraries(qfusion_catch_main PUBLIC Catch2::Catch2)
target_compile_definitions(qfusion_catch_main PUBLIC CATCH_CONFIG_ENABLE_BENCHMARKING)

# qfusion_add_test(NAME SOURCES... LIBS ...): one Catch2 binary, each TEST_CASE
# registered with CTest.
function(qfusion_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE qfusion_catch_main qfusion::warnings ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/support)
  # Cross builds run under qemu-user, which does not emulate every socket
  # option: cases tagged [kernel] need the real kernel (tests/hil has one).
  set(spec "")
  if(CMAKE_CROSSCOMPILING)
    set(spec TEST_SPEC "~[kernel]")
  endif()
  # -w NoTests: a filter that matches no test case exits non-zero instead of
  # passing (Catch2 2.13 exits 0 when nothing matched). Debian's Catch.cmake
  # (2.13) has no DISCOVERY_TIMEOUT: any word after EXTRA_ARGS reaches the
  # binary as a test filter.
  catch_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES LABELS "${ARG_LABELS}"
                       EXTRA_ARGS -w NoTests ${spec})
  set_property(GLOBAL APPEND PROPERTY QFUSION_CATCH_BINARIES ${name})
endfunction()

add_subdirectory(core)
add_subdirectory(sim)
foreach(part platform hil cross package)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()

# Every Catch2 test case is one ctest: each binary's case count must equal the
# number of ctests registered under its prefix (a name that discovery splits,
# or a case it drops, shows up as a difference).
get_property(qfusion_catch_binaries GLOBAL PROPERTY QFUSION_CATCH_BINARIES)
set(qfusion_catch_files "")
foreach(bin IN LISTS qfusion_catch_binaries)
  list(APPEND qfusion_catch_files "${bin}=$<TARGET_FILE:${bin}>")
endforeach()
# '|'-separated: a ';' in a COMMAND argument would split it.
string(JOIN "|" qfusion_catch_files ${qfusion_catch_files})
string(JOIN "|" qfusion_catch_emulator ${CMAKE_CROSSCOMPILING_EMULATOR})
set(qfusion_catch_spec "")
if(CMAKE_CROSSCOMPILING)
  set(qfusion_catch_spec "~[kernel]")
endif()
add_test(NAME catch_case_count
         COMMAND ${CMAKE_COMMAND}
                 "-DBINARIES=${qfusion_catch_files}"
                 "-DEMULATOR=${qfusion_catch_emulator}"
                 "-DSPEC=${qfusion_catch_spec}"
                 -DCTEST=${CMAKE_CTEST_COMMAND}
                 -DBUILD_DIR=${CMAKE_BINARY_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_case_count.cmake)
set_tests_properties(catch_case_count PROPERTIES LABELS "harness")

# The benchmark table's pass/fail logic (scripts/bench.sh --strict relies on it).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME scripts_bench_table
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_bench_table.py)
  set_tests_properties(scripts_bench_table PROPERTIES LABELS "harness")
  # scripts/bootstrap.sh's sets: the main job's `run` set covers what this
  # build's configure found (a native build: the cross presets' compilers
  # are the test set's).
  if(NOT CMAKE_CROSSCOMPILING)
    add_test(NAME scripts_bootstrap_sets
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_bootstrap_sets.py
                     ${CMAKE_SOURCE_DIR}/scripts/bootstrap.sh ${CMAKE_BINARY_DIR}/CMakeCache.txt)
    set_tests_properties(scripts_bootstrap_sets PROPERTIES LABELS "harness")
  endif()
endif()

# The window prediction's limit (scripts/window_limit.py, docs/method.md):
# numpy (python3-numpy) is a required package, so the first python that
# imports it runs the test; without one the test fails (ImportError).
set(_qf_numpy_python "${Python3_EXECUTABLE}")
foreach(_py IN ITEMS /usr/bin/python3 "${Python3_EXECUTABLE}")
  if(_py AND EXISTS "${_py}")
    execute_process(COMMAND "${_py}" -c "import numpy" RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_QUIET)
    if(_rc EQUAL 0)
      set(_qf_numpy_python "${_py}")
      break()
    endif()
  endif()
endforeach()
if(NOT _qf_numpy_python)
  set(_qf_numpy_python python3)
endif()
add_test(NAME scripts_window_limit
         COMMAND ${_qf_numpy_python} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_window_limit.py)
set_tests_properties(scripts_window_limit PROPERTIES LABELS "scripts;method")

if(QFUSION_BUILD_BENCH)
  add_subdirectory(bench)
endif()
