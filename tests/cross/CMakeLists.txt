# tests/cross: checks that only make sense in a cross build (aarch64, armhf),
# run by ctest under qemu-user (CMAKE_CROSSCOMPILING_EMULATOR).
if(NOT CMAKE_CROSSCOMPILING)
  return()
endif()

# pkg-config must have found the TARGET's libraries (toolchains/ point
# PKG_CONFIG_LIBDIR at /usr/lib/<triplet>/pkgconfig only): a host .pc file
# leaking in would resolve to /usr/lib/x86_64-linux-gnu. FindPkgConfig caches
# every library it resolved as pkgcfg_lib_<prefix>_<name>.
get_cmake_property(_cache CACHE_VARIABLES)
list(FILTER _cache INCLUDE REGEX "^pkgcfg_lib_")
set(_pkg_libs "")
foreach(_v IN LISTS _cache)
  set(_lib "$CACHE{${_v}}")
  if(NOT _lib MATCHES "^/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/")
    message(FATAL_ERROR "${_v} resolved to '${_lib}', not the target's /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}: "
                        "host pkg-config files leaked into the cross build")
  endif()
  list(APPEND _pkg_libs "${_lib}")
endforeach()
set(_gpiod "$CACHE{pkgcfg_lib_LIBGPIOD_gpiod}")
if(TARGET qfusion_linux AND NOT _gpiod)
  message(FATAL_ERROR "libgpiod was not found through pkg-config (pkgcfg_lib_LIBGPIOD_gpiod)")
endif()
list(JOIN _pkg_libs "|" _pkg_libs)

set(QFUSION_REFERENCE_BUILD "${PROJECT_SOURCE_DIR}/build/host" CACHE PATH
    "Native build tree whose qfusion-replay / qfusion-sim the cross build is compared with (tests/cross)")

string(REPLACE ";" "|" _emu "${CMAKE_CROSSCOMPILING_EMULATOR}")

# The machine of the built programs and of the libraries they link.
if(CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
  set(_machine "AArch64")
  set(_class "ELF64")
else()
  set(_machine "ARM")
  set(_class "ELF32")
endif()
if(TARGET qfusion_linux AND TARGET qfusiond)
  add_test(NAME cross_target_binaries
           COMMAND ${CMAKE_COMMAND} -DMACHINE=${_machine} -DCLASS=${_class}
                   "-DFILES=$<TARGET_FILE:qfusiond>|$<TARGET_FILE:qfusion-replay>|$<TARGET_FILE:qfusion-sim>|${_pkg_libs}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_machine.cmake)
  set_tests_properties(cross_target_binaries PROPERTIES LABELS "cross;unit")
endif()

if(TARGET qfusion-replay AND TARGET qfusion-sim-record AND TARGET qfusion-sim)
  add_test(NAME cross_replay_bit_identical
           COMMAND ${CMAKE_COMMAND}
                   -DREF_REPLAY=${QFUSION_REFERENCE_BUILD}/platform/app/qfusion-replay
                   -DREF_RECORD=${QFUSION_REFERENCE_BUILD}/platform/app/qfusion-sim-record
                   -DREF_SIM=${QFUSION_REFERENCE_BUILD}/sim/qfusion-sim
                   -DREPLAY=$<TARGET_FILE:qfusion-replay>
                   -DRECORD=$<TARGET_FILE:qfusion-sim-record>
                   -DSIM=$<TARGET_FILE:qfusion-sim>
                   "-DEMULATOR=${_emu}"
                   -DCONFIG=${CMAKE_CURRENT_SOURCE_DIR}/replay_config.toml
                   -DFD_RECORDING=${CMAKE_CURRENT_SOURCE_DIR}/fd_recording
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/replay_identical
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/replay_identical.cmake)
  set_tests_properties(cross_replay_bit_identical PROPERTIES LABELS "cross;integration")
endif()

# The target ABI where layouts matter: time_t, the kernel's 64-bit timespec
# for SO_TIMESTAMPING_NEW, and libgpiod v1's event struct as the library was
# built (armhf: 32-bit time_t; -D_TIME_BITS=64 would break it).
if(TARGET qfusion_linux)
  qfusion_add_test(cross_abi_tests
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/abi_test.cpp
    LIBS qfusion::linux
    LABELS "cross;unit")
endif()
