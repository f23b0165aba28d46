# HIL tests on the real kernel stacks: Debian 12's kernel under QEMU/TCG with
# vcan and gpio-sim (scripts/hil/). ctest label "hil"; exit code 77 (QEMU
# cannot run here) is reported as a loud SKIP, not a pass.
if(NOT TARGET qfusiond)
  return()
endif()

find_package(CLI11 CONFIG REQUIRED)
add_executable(qfusion-hil-check hil_check.cpp hil_check_report.cpp hil_check_inputs.cpp
  hil_check_nominal.cpp hil_check_stats.cpp hil_check_health.cpp hil_check_latency.cpp
  hil_check_same.cpp hil_check_fused.cpp hil_check_alloc.cpp hil_check_ratio.cpp hil_check_nav.cpp)
target_link_libraries(qfusion-hil-check PRIVATE qfusion::daemon_config qfusion::protocol CLI11::CLI11 qfusion::warnings)
add_executable(qfusion-hil-echo hil_echo.cpp)
target_link_libraries(qfusion-hil-echo PRIVATE qfusion::linux qfusion::warnings)
# The raw reference doing qfusiond's I/O on its configuration (t70's ratios).
add_executable(qfusion-hil-raw-echo hil_raw_echo.cpp)
target_link_libraries(qfusion-hil-raw-echo PRIVATE qfusion::linux qfusion::daemon_config qfusion::warnings)
# The LD_PRELOAD allocation counter for qfusiond in the VM, and its self-test.
add_library(qfusion_hil_alloc_count MODULE alloc_count.cpp)
target_link_libraries(qfusion_hil_alloc_count PRIVATE qfusion::warnings)
add_executable(qfusion-hil-alloc-probe alloc_probe.cpp)
target_link_libraries(qfusion-hil-alloc-probe PRIVATE qfusion::warnings)

set(QFUSION_HIL_BINARIES qfusiond qfusion-sim-feed qfusion-hil-check qfusion-hil-echo
  qfusion-hil-raw-echo qfusion-hil-alloc-probe qfusion_hil_alloc_count)
if(TARGET qfusion-replay)
  list(APPEND QFUSION_HIL_BINARIES qfusion-replay)
endif()
if(TARGET qfusion-monitor)  # t80_monitor.sh
  list(APPEND QFUSION_HIL_BINARIES qfusion-monitor)
endif()
set(_hil_bins "")
foreach(b IN LISTS QFUSION_HIL_BINARIES)
  list(APPEND _hil_bins "$<TARGET_FILE:${b}>")
endforeach()
list(JOIN _hil_bins ":" _hil_bins_joined)

# One ctest for the whole VM boot (every tests/hil/t*.sh runs in it), alone
# (RUN_SERIAL) so the in-VM measurements are not disturbed by other tests.
add_test(NAME hil:vm
         COMMAND ${CMAKE_SOURCE_DIR}/scripts/hil/run.sh ${CMAKE_BINARY_DIR})
set_tests_properties(hil:vm PROPERTIES
  LABELS "hil"
  SKIP_RETURN_CODE 77
  TIMEOUT 900
  RUN_SERIAL TRUE
  ENVIRONMENT "QFUSION_HIL_BINS=${_hil_bins_joined}")

# The power-cut test (scripts/hil/powercut.sh): the VM booted 7 times with an
# ext4 virtio disk, qemu SIGKILLed under a checkpointing qfusiond 6 times at
# fixed-seed moments. ~2-3 min here; exit 77 only without qemu-system-x86_64.
add_test(NAME hil:powercut
         COMMAND ${CMAKE_SOURCE_DIR}/scripts/hil/powercut.sh ${CMAKE_BINARY_DIR} 6 20261217)
set_tests_properties(hil:powercut PROPERTIES
  LABELS "hil;checkpoint"
  SKIP_RETURN_CODE 77
  TIMEOUT 600
  RUN_SERIAL TRUE
  ENVIRONMENT "QFUSION_HIL_BINS=$<TARGET_FILE:qfusiond>")
